// Byte-at-a-time MSP v1 request parser (`$M<` size cmd payload crc). It never blocks and never
// writes past its 64-byte buffer: a size above proto::kMspPayloadMax is dropped at once, as
// MultiWii does, and every failure returns to hunting for '$', so a valid frame after garbage
// is still found. feed() reports each failure so the caller can count it.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

class MspParser {
 public:
  enum Result : uint8_t { kNone, kFrame, kBadCrc, kOversize };

  Result feed(uint8_t b);
  void reset() { state_ = kIdle; }
  // Payload bytes in bulk, as if fed one at a time (they never complete a frame, the checksum
  // byte does): while a payload is being read, takes up to n of p and returns how many it took.
  // The receive path spends most of its bytes here instead of a call and a state test each.
  bool in_payload() const { return state_ == kPayload; }
  uint8_t feed_payload(const uint8_t* p, uint8_t n);

  // A request whose bytes stop for more than kMspFrameTimeoutMs mid-frame (its sender went
  // away) is dropped, so the next sender's first frame is read from its start. mark() stamps
  // the arrival of bytes; expired() drops a stale partial frame and says so.
  void mark(uint32_t now_ms) { last_ms_ = now_ms; }
  bool busy() const { return state_ != kIdle; }
  bool expired(uint32_t now_ms) {
    if (state_ == kIdle || now_ms - last_ms_ <= proto::kMspFrameTimeoutMs) return false;
    state_ = kIdle;
    return true;
  }

  // The last complete frame; valid until the next feed().
  uint8_t cmd() const { return cmd_; }
  uint8_t size() const { return size_; }
  const uint8_t* payload() const { return buf_; }

 private:
  enum State : uint8_t { kIdle, kM, kDir, kSize, kCmd, kPayload, kCrc };
  State state_ = kIdle;
  uint8_t size_ = 0, cmd_ = 0, n_ = 0, crc_ = 0;
  uint32_t last_ms_ = 0;
  uint8_t buf_[proto::kMspPayloadMax];
};

// Inline: it runs in the receive drain (in main()) several times per HIL period.
__attribute__((always_inline)) inline uint8_t MspParser::feed_payload(const uint8_t* p, uint8_t n) {
  if (state_ != kPayload) return 0;
  const uint8_t left = static_cast<uint8_t>(size_ - n_), take = left < n ? left : n;
  uint8_t* out = buf_ + n_;
  uint8_t crc = crc_;
  for (uint8_t i = take; i; --i) {
    const uint8_t b = *p++;
    *out++ = b;
    crc ^= b;
  }
  crc_ = crc;
  n_ = static_cast<uint8_t>(n_ + take);
  if (n_ == size_) state_ = kCrc;
  return take;
}

}  // namespace fc
