// PPM frame assembly from capture timestamps: sync, channel values, validation, silence.
#include <doctest.h>

#include <vector>

#include "ppm_decoder.h"
#include "ppm_signal.h"

using fc::PpmDecoder;

namespace {

struct Rx {
  PpmDecoder d;
  PpmSignal sig;
  int frames = 0, bad = 0;

  // Feeds the edges; counts results.
  void feed(const std::vector<uint16_t>& edges) {
    for (uint16_t t : edges) {
      const PpmDecoder::Result r = d.edge(t, sig.now_ms);
      frames += r == PpmDecoder::kFrame;
      bad += r == PpmDecoder::kBad;
    }
  }
  void send(std::initializer_list<uint16_t> us) { feed(sig.frame(us)); }
};

const std::initializer_list<uint16_t> kSticks = {1500, 1600, 1400, 1000, 2000, 1000, 1500, 1234};

}  // namespace

TEST_CASE("a frame is complete at the sync gap that follows it; values in us") {
  Rx rx;
  rx.send(kSticks);  // the first edge (after the idle line) starts a frame
  CHECK(rx.frames == 0);
  rx.send(kSticks);  // collected, then completed by the next frame's first edge
  CHECK(rx.frames == 1);
  CHECK(rx.bad == 0);
  REQUIRE(rx.d.count() == 8);
  const uint16_t want[8] = {1500, 1600, 1400, 1000, 2000, 1000, 1500, 1234};
  for (int i = 0; i < 8; ++i) CHECK(rx.d.channels()[i] == want[i]);
  for (int i = 0; i < 10; ++i) rx.send(kSticks);
  CHECK(rx.frames == 11);
}

TEST_CASE("the 16-bit timer wraps inside frames without effect") {
  Rx rx;
  rx.sig.ticks = 0xFF00;
  for (int i = 0; i < 8; ++i) rx.send({1100, 1900, 1500, 1500, 1500, 1500, 1500, 1500});
  CHECK(rx.frames == 7);
  CHECK(rx.bad == 0);
  CHECK(rx.d.channels()[0] == 1100);
  CHECK(rx.d.channels()[1] == 1900);
}

TEST_CASE("half-microsecond ticks round to the nearest us") {
  PpmDecoder d;
  d.edge(0, 0);
  d.edge(8000, 4);         // sync
  d.edge(8000 + 3001, 5);  // 1500.5 us
  for (int i = 1; i < 8; ++i) d.edge(static_cast<uint16_t>(8000 + 3001 + 2998 * i), 6);
  CHECK(d.edge(static_cast<uint16_t>(8000 + 3001 + 2998 * 7 + 9000), 20) == PpmDecoder::kFrame);
  CHECK(d.channels()[0] == 1501);
  CHECK(d.channels()[1] == 1499);
}

// Note: a frame completes at the next frame's first edge, so each send() below ends the
// frame sent before it.

TEST_CASE("channels outside min_us..max_us drop the frame until the next sync") {
  Rx rx;
  rx.send(kSticks);
  rx.send({1500, 850, 1500, 1000, 1000, 1000, 1000, 1000});  // below min_us
  CHECK(rx.frames == 1);                                     // the first one
  CHECK(rx.bad == 1);
  rx.send({1500, 2150, 1500, 1000, 1000, 1000, 1000, 1000});  // above max_us
  CHECK(rx.frames == 1);
  CHECK(rx.bad == 2);
  rx.send(kSticks);
  rx.send(kSticks);
  CHECK(rx.frames == 2);  // the frame after the bad ones was collected afresh
  CHECK(rx.bad == 2);
}

TEST_CASE("a lost edge merges two channels; a spurious one splits one: both are bad") {
  Rx rx;
  rx.send(kSticks);
  std::vector<uint16_t> lost = rx.sig.frame(kSticks);
  lost.erase(lost.begin() + 3);  // channels 2 and 3 merge: 2400 us
  rx.feed(lost);
  CHECK(rx.frames == 1);
  CHECK(rx.bad == 1);
  std::vector<uint16_t> extra = rx.sig.frame(kSticks);
  extra.insert(extra.begin() + 5, static_cast<uint16_t>(extra[4] + 1000));  // 2000 -> 500+1500
  rx.feed(extra);
  CHECK(rx.bad == 2);
  rx.send(kSticks);
  rx.send(kSticks);
  CHECK(rx.frames == 2);
  CHECK(rx.bad == 2);
}

TEST_CASE("more channels than [rc] lists is bad; a sync gap is a gap of sync_min_us or more") {
  Rx rx;
  rx.send(kSticks);
  rx.send({1500, 1500, 1500, 1500, 1500, 1500, 1500, 1500, 1500});
  CHECK(rx.frames == 1);
  CHECK(rx.bad == 1);  // the ninth channel
  // A 2.9 ms interval after eight channels is neither a channel nor a sync: bad.
  PpmDecoder d;
  d.edge(0, 0);
  for (int i = 1; i <= 8; ++i) d.edge(static_cast<uint16_t>(2 * 1500 * i), 1);
  CHECK(d.edge(static_cast<uint16_t>(2 * 1500 * 8 + 2 * 2900), 20) == PpmDecoder::kBad);
  for (int i = 1; i <= 8; ++i) d.edge(static_cast<uint16_t>(2 * 1500 * (8 + i) + 2 * 2900), 21);
  CHECK(d.edge(static_cast<uint16_t>(2 * 1500 * 16 + 2 * 2900 + 2 * 3000), 40) ==
        PpmDecoder::kNone);
}

TEST_CASE("a receiver with fewer channels: accepted once two frames agree; AUX read low") {
  Rx rx;
  const std::initializer_list<uint16_t> six = {1500, 1500, 1500, 1100, 2000, 1900};
  rx.send(six);
  rx.send(six);  // ends the first: a first short frame waits for confirmation, not counted bad
  CHECK(rx.frames == 0);
  CHECK(rx.bad == 0);
  rx.send(six);
  CHECK(rx.frames == 1);
  CHECK(rx.d.count() == 6);
  CHECK(rx.d.channels()[5] == 1900);
  CHECK(rx.d.channels()[6] == 1000);
  CHECK(rx.d.channels()[7] == 1000);
  // A spurious edge in a six-channel stream makes a seven-channel frame in range: refused.
  std::vector<uint16_t> extra = rx.sig.frame(six);
  extra.insert(extra.begin() + 5, static_cast<uint16_t>(extra[4] + 2 * 1000));  // 2000 -> 1000+1000
  rx.feed(extra);
  CHECK(rx.frames == 2);
  rx.send(six);  // ends the seven-channel frame
  CHECK(rx.frames == 2);
  CHECK(rx.bad == 1);
  rx.send(six);  // six after seven: unconfirmed again, and bad
  CHECK(rx.bad == 2);
  rx.send(six);
  CHECK(rx.frames == 3);
  // Fewer than min_channels: bad.
  rx.send({1500, 1500, 1500});
  rx.send(six);
  CHECK(rx.bad == 3);
}

TEST_CASE("silence: idle() restarts the timing after kGapMs; a wrapped interval is ignored") {
  Rx rx;
  rx.send(kSticks);
  rx.send(kSticks);
  REQUIRE(rx.frames == 1);
  // The receiver stops for 40 ms (the timer wraps): the decoder is told of the silence.
  rx.sig.ticks = static_cast<uint16_t>(rx.sig.ticks + 2 * 40000 - 2 * proto::kRcFrameUs);
  rx.sig.now_ms += 40;
  rx.d.idle(rx.sig.now_ms - 11);  // not yet kGapMs since the last edge
  rx.d.idle(rx.sig.now_ms - 1);
  // The first edge after it only restarts the timing; the frame after the next gap counts.
  rx.send(kSticks);
  CHECK(rx.frames == 1);
  CHECK(rx.bad == 0);
  rx.send(kSticks);
  CHECK(rx.frames == 2);
}

TEST_CASE("lost(): after lost captures the decoder waits for a sync gap") {
  Rx rx;
  rx.send(kSticks);
  std::vector<uint16_t> half = rx.sig.frame(kSticks);
  half.resize(4);
  rx.feed(half);  // ends the first frame
  REQUIRE(rx.frames == 1);
  rx.d.lost();
  rx.send(kSticks);  // its first edge only restarts the timing
  rx.send(kSticks);  // collected after the sync gap
  CHECK(rx.frames == 1);
  CHECK(rx.bad == 0);
  rx.send(kSticks);
  CHECK(rx.frames == 2);
}

TEST_CASE("a first edge in mid-frame (boot) makes a short frame, which is not accepted") {
  Rx rx;
  std::vector<uint16_t> tail = rx.sig.frame(kSticks);
  tail.erase(tail.begin(), tail.begin() + 4);  // capture starts at channel 4
  rx.feed(tail);
  rx.send(kSticks);  // ends the 4-channel fragment: unconfirmed, not counted
  CHECK(rx.frames == 0);
  CHECK(rx.bad == 0);
  rx.send(kSticks);
  CHECK(rx.frames == 1);
  CHECK(rx.d.channels()[0] == 1500);
  CHECK(rx.d.channels()[7] == 1234);
}
