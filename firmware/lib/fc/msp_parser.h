// Byte-at-a-time MSP v1 request parser (`$M<` size cmd payload crc). It never blocks and never
// writes past its buffer: a size above proto::kMspPayloadMax is dropped at once, as MultiWii
// does, and every failure returns to hunting for '$', so a valid frame after garbage is still
// found. feed() reports each failure so the caller can count it.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

class MspParser {
 public:
  enum Result : uint8_t { kNone, kFrame, kBadCrc, kOversize };

  Result feed(uint8_t b);
  void reset() {
    state_ = kIdle;
    rd_ = end_ = 0;
  }
  // Payload bytes in bulk, as if fed one at a time (they never complete a frame, the checksum
  // byte does): while a payload is being read, takes up to n of p and returns how many it took.
  // The receive path spends most of its bytes here instead of a call and a state test each.
  bool in_payload() const { return state_ == kPayload; }
  uint8_t feed_payload(const uint8_t* p, uint8_t n);
  // The next byte fed completes a frame (its checksum byte): the caller makes room for a reply.
  bool at_crc() const { return state_ == kCrc; }

  // A request whose bytes stop for more than kMspFrameTimeoutMs mid-frame (its sender went
  // away) is dropped, so the next sender's frames are read from their start. mark() stamps
  // the arrival of bytes; expired() drops a stale partial frame and says so.
  void mark(uint32_t now_ms) { last_ms_ = now_ms; }
  bool busy() const { return state_ != kIdle; }
  bool expired(uint32_t now_ms) {
    if (state_ == kIdle || now_ms - last_ms_ <= proto::kMspFrameTimeoutMs) return false;
    state_ = kIdle;
    return true;
  }

  // Resync: a frame that fails its checksum may have swallowed the start of the next sender's
  // request (a half frame left within the timeout). Its bytes from the first '$' after its
  // header are parsed again: while replaying(), resume() feeds the next of them (and feed()
  // must wait, the replay reading where a new byte's frame would be written).
  bool replaying() const { return end_ != 0; }  // one byte to test: the receive drain's, per tick
  Result resume();

  // The last complete frame; valid until the next feed() or resume().
  uint8_t cmd() const { return buf_[kCmdAt]; }
  uint8_t size() const { return buf_[kSizeAt]; }
  const uint8_t* payload() const { return buf_ + kPayloadAt; }

 private:
  enum State : uint8_t { kIdle, kM, kDir, kSize, kCmd, kPayload, kCrc };
  // A frame's bytes after `$M<` in order, so that a failed one can be parsed again in place:
  // a frame found in them is written behind the byte being read.
  static constexpr uint8_t kSizeAt = 0, kCmdAt = 1, kPayloadAt = 2;
  __attribute__((noinline)) Result bad_crc();  // rare: feed() keeps its few registers

  State state_ = kIdle;
  uint8_t n_ = 0, crc_ = 0, rd_ = 0, end_ = 0;
  uint32_t last_ms_ = 0;
  uint8_t buf_[kPayloadAt + proto::kMspPayloadMax + 1];  // + the checksum byte
};

// Inline: it runs in the receive drain (in main()) several times per HIL period.
__attribute__((always_inline)) inline uint8_t MspParser::feed_payload(const uint8_t* p, uint8_t n) {
  if (state_ != kPayload) return 0;
  const uint8_t left = static_cast<uint8_t>(buf_[kSizeAt] - n_), take = left < n ? left : n;
  uint8_t* out = buf_ + kPayloadAt + n_;
  uint8_t crc = crc_;
  for (uint8_t i = take; i; --i) {
    const uint8_t b = *p++;
    *out++ = b;
    crc ^= b;
  }
  crc_ = crc;
  n_ = static_cast<uint8_t>(n_ + take);
  if (n_ == buf_[kSizeAt]) state_ = kCrc;
  return take;
}

}  // namespace fc
