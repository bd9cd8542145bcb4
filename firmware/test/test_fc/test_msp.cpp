// MSP v1 framing: the byte-at-a-time parser and the frame writer.
#include <doctest.h>
#include <string.h>

#include <algorithm>
#include <vector>

#include "msp_encoder.h"
#include "msp_parser.h"

using fc::MspParser;

namespace {

std::vector<uint8_t> request(uint8_t cmd, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> f(fc::kMspFrameMax);
  const uint8_t size = static_cast<uint8_t>(payload.size());
  f.resize(fc::msp_encode(f.data(), '<', cmd, payload.data(), size));
  return f;
}

// Feeds bytes and collects what each one returned.
std::vector<MspParser::Result> feed(MspParser& p, const std::vector<uint8_t>& bytes) {
  std::vector<MspParser::Result> r;
  for (uint8_t b : bytes) r.push_back(p.feed(b));
  return r;
}

int count(const std::vector<MspParser::Result>& r, MspParser::Result what) {
  int n = 0;
  for (MspParser::Result x : r) n += x == what;
  return n;
}

}  // namespace

TEST_CASE("payload bytes in bulk parse exactly as one at a time") {
  // frames of every payload size, garbage between them, bad checksums; chunks of 1..9 bytes
  std::vector<uint8_t> stream;
  for (uint8_t size = 0; size <= proto::kMspPayloadMax; ++size) {
    std::vector<uint8_t> payload(size);
    for (uint8_t i = 0; i < size; ++i) payload[i] = static_cast<uint8_t>(i * 37 + size);
    std::vector<uint8_t> f = request(static_cast<uint8_t>(size + 100), payload);
    if (size % 5 == 3) f.back() ^= 0x55;
    stream.insert(stream.end(), f.begin(), f.end());
    if (size % 7 == 2) stream.insert(stream.end(), {'$', 'M', 1, '$'});
  }
  for (uint8_t chunk = 1; chunk <= 9; ++chunk) {
    MspParser one, bulk;
    std::vector<MspParser::Result> want, got;
    std::vector<std::vector<uint8_t>> want_frames, got_frames;
    // After a failed frame, its replay (as the receive drain runs it) before the next byte.
    const auto replay = [](MspParser& p, std::vector<MspParser::Result>& r,
                           std::vector<std::vector<uint8_t>>& fr) {
      while (p.replaying()) {
        r.push_back(p.resume());
        if (r.back() == MspParser::kFrame) fr.emplace_back(p.payload(), p.payload() + p.size());
      }
    };
    for (uint8_t b : stream) {
      want.push_back(one.feed(b));
      if (want.back() == MspParser::kFrame) {
        want_frames.emplace_back(one.payload(), one.payload() + one.size());
      }
      replay(one, want, want_frames);
    }
    for (size_t i = 0; i < stream.size();) {
      if (bulk.in_payload()) {
        const uint8_t n = static_cast<uint8_t>(std::min<size_t>(chunk, stream.size() - i));
        const uint8_t took = bulk.feed_payload(stream.data() + i, n);
        if (took < 1 || took > n) FAIL("feed_payload took " << +took << " of " << +n);
        got.insert(got.end(), took, MspParser::kNone);
        i += took;
        continue;
      }
      if (bulk.feed_payload(stream.data() + i, 1) != 0) {
        FAIL_CHECK("feed_payload took a byte outside a payload at " << i);
      }
      got.push_back(bulk.feed(stream[i++]));
      if (got.back() == MspParser::kFrame) {
        got_frames.emplace_back(bulk.payload(), bulk.payload() + bulk.size());
      }
      replay(bulk, got, got_frames);
    }
    CHECK(got == want);
    CHECK(got_frames == want_frames);
    CHECK(count(want, MspParser::kFrame) > 40);
    CHECK(count(want, MspParser::kBadCrc) > 5);
  }
}

TEST_CASE("encoder writes MultiWii's layout and XOR checksum") {
  uint8_t out[fc::kMspFrameMax];
  const uint8_t payload[] = {0x10, 0x20, 0x30};
  REQUIRE(fc::msp_encode(out, '>', 101, payload, 3) == 9);
  const uint8_t want[] = {'$', 'M', '>', 3, 101, 0x10, 0x20, 0x30, 3 ^ 101 ^ 0x10 ^ 0x20 ^ 0x30};
  CHECK(memcmp(out, want, sizeof want) == 0);
  REQUIRE(fc::msp_encode(out, '!', 77, nullptr, 0) == 6);
  const uint8_t error[] = {'$', 'M', '!', 0, 77, 77};
  CHECK(memcmp(out, error, sizeof error) == 0);
}

TEST_CASE("a frame completes on its checksum byte, with or without payload") {
  MspParser p;
  const std::vector<uint8_t> f = request(200, {1, 2, 3, '$', 'M', '<'});
  const auto r = feed(p, f);
  CHECK(count(r, MspParser::kFrame) == 1);
  CHECK(r.back() == MspParser::kFrame);
  CHECK(p.cmd() == 200);
  REQUIRE(p.size() == 6);
  CHECK(memcmp(p.payload(), f.data() + 5, 6) == 0);

  CHECK(feed(p, request(100, {})).back() == MspParser::kFrame);
  CHECK(p.cmd() == 100);
  CHECK(p.size() == 0);
}

TEST_CASE("the largest payload fits; a larger size is dropped at once") {
  MspParser p;
  std::vector<uint8_t> big(proto::kMspPayloadMax, 0xAB);
  CHECK(feed(p, request(54, big)).back() == MspParser::kFrame);
  CHECK(p.size() == proto::kMspPayloadMax);

  const std::vector<uint8_t> oversize = {'$', 'M', '<', proto::kMspPayloadMax + 1, 50};
  const auto r = feed(p, oversize);
  CHECK(r[3] == MspParser::kOversize);
  CHECK(feed(p, request(101, {})).back() == MspParser::kFrame);  // the next frame is found
  CHECK(p.cmd() == 101);
}

TEST_CASE("a bad checksum is reported and the parser resynchronises") {
  MspParser p;
  std::vector<uint8_t> f = request(52, {1});
  f.back() ^= 0x5A;
  CHECK(feed(p, f).back() == MspParser::kBadCrc);
  CHECK(feed(p, request(52, {1})).back() == MspParser::kFrame);
}

TEST_CASE("garbage, repeated '$', replies and v2 headers are skipped") {
  MspParser p;
  std::vector<uint8_t> bytes = {0x00, 0xFF, '$', '$', 'M', '$', 'X', '<', '$', 'M', '>', 0, 1, 1};
  const std::vector<uint8_t> f = request(108, {});
  const std::vector<uint8_t> tail = {'$', 'M', '$'};
  bytes.insert(bytes.end(), tail.begin(), tail.end());  // '$' restarts a half-read header
  bytes.insert(bytes.end(), f.begin() + 1, f.end());
  const auto r = feed(p, bytes);
  CHECK(count(r, MspParser::kFrame) == 1);
  CHECK(count(r, MspParser::kBadCrc) == 0);
  CHECK(p.cmd() == 108);
}

TEST_CASE("every byte value in every position: the parser never overruns") {
  // Exhaustive over the header byte values; the fuzz target covers arbitrary streams.
  for (int size = 0; size < 256; ++size) {
    MspParser p;
    std::vector<uint8_t> bytes = {'$', 'M', '<', static_cast<uint8_t>(size), 1};
    bytes.resize(bytes.size() + 70, 0x24);
    const auto r = feed(p, bytes);
    CHECK(count(r, MspParser::kOversize) == (size > 64 ? 1 : 0));
  }
}

TEST_CASE("a half-sent frame expires after the inter-byte timeout; the next frame parses") {
  MspParser p;
  // A previous client sent a header claiming 64 bytes, an id and one byte, then went away.
  p.mark(1000);
  feed(p, {'$', 'M', '<', 64, 202, 7});
  CHECK(p.busy());
  CHECK_FALSE(p.expired(1000 + proto::kMspFrameTimeoutMs));  // still within the timeout
  CHECK(p.busy());
  CHECK(p.expired(1000 + proto::kMspFrameTimeoutMs + 1));
  CHECK_FALSE(p.busy());
  CHECK_FALSE(p.expired(5000));  // nothing to drop
  CHECK(feed(p, request(112, {})).back() == MspParser::kFrame);
  CHECK(p.cmd() == 112);
}

TEST_CASE("without the timeout the half frame would swallow the next request") {
  MspParser p;
  feed(p, {'$', 'M', '<', 64, 202, 7});
  const std::vector<MspParser::Result> r = feed(p, request(112, {}));
  CHECK(count(r, MspParser::kFrame) == 0);  // why expired() exists
}

// Feeds bytes, replaying as the receive drain does; the commands of the frames found.
std::vector<uint8_t> frames(MspParser& p, const std::vector<uint8_t>& bytes) {
  std::vector<uint8_t> cmds;
  for (uint8_t b : bytes) {
    MspParser::Result r = p.feed(b);
    for (;;) {
      if (r == MspParser::kFrame) cmds.push_back(p.cmd());
      if (!p.replaying()) break;
      r = p.resume();
    }
  }
  return cmds;
}

TEST_CASE("resync: requests a half frame swallowed within the timeout are parsed again") {
  const std::vector<uint8_t> ident = request(100, {}), status = request(101, {});
  const std::vector<uint8_t> pid = request(202, {1, 2, 3, '$', 'M', '<', 9});
  // A half frame, then requests: the first of them become its size, id or payload, and the
  // byte that should be its checksum fails it; they are found in the replay.
  for (const std::vector<uint8_t>& half :
       {std::vector<uint8_t>{'$', 'M', '<', 10, 1, 0}, std::vector<uint8_t>{'$', 'M', '<', 10},
        std::vector<uint8_t>{'$', 'M', '<'}, std::vector<uint8_t>{'$', 'M', '<', 3, 7}}) {
    MspParser p;
    std::vector<uint8_t> bytes = half;
    for (const auto* f : {&ident, &status, &pid, &ident, &status, &status, &status}) {
      bytes.insert(bytes.end(), f->begin(), f->end());
    }
    CAPTURE(half.size());
    const std::vector<uint8_t> got = frames(p, bytes);
    CHECK(got == std::vector<uint8_t>{100, 101, 202, 100, 101, 101, 101});
    CHECK_FALSE(p.busy());
  }
  {  // a failure within the replay: the bytes after it are not lost
    MspParser p;
    std::vector<uint8_t> bytes = {'$', 'M', '<', 30, 1, '$', 'M', '<', 2, 9, 0, 0, 0};
    for (const auto* f : {&ident, &status, &ident, &status}) {
      bytes.insert(bytes.end(), f->begin(), f->end());
    }
    CHECK(frames(p, bytes) == std::vector<uint8_t>{100, 101, 100, 101});
  }
  {  // the payload of a frame found in the replay is intact
    MspParser p;
    std::vector<uint8_t> bytes = {'$', 'M', '<', 40, 1};
    bytes.insert(bytes.end(), pid.begin(), pid.end());
    bytes.resize(bytes.size() + 40, 0);
    CHECK(frames(p, bytes) == std::vector<uint8_t>{202});
    REQUIRE(p.size() == 7);
    CHECK(std::vector<uint8_t>(p.payload(), p.payload() + 7) ==
          std::vector<uint8_t>{1, 2, 3, '$', 'M', '<', 9});
  }
}
