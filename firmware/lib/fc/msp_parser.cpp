#include "msp_parser.h"

#include <string.h>

namespace fc {

MspParser::Result MspParser::feed(uint8_t b) {
  if (state_ == kPayload) {  // most bytes: kept off the switch's jump table
    buf_[kPayloadAt + n_++] = b;
    crc_ ^= b;
    if (n_ == buf_[kSizeAt]) state_ = kCrc;
    return kNone;
  }
  switch (state_) {
    case kIdle:
      if (b == '$') state_ = kM;
      break;
    case kM:
      state_ = b == 'M' ? kDir : (b == '$' ? kM : kIdle);
      break;
    case kDir:
      state_ = b == '<' ? kSize : (b == '$' ? kM : kIdle);
      break;
    case kSize:
      if (b > proto::kMspPayloadMax) {
        state_ = kIdle;
        return kOversize;
      }
      buf_[kSizeAt] = crc_ = b;
      state_ = kCmd;
      break;
    case kCmd:
      buf_[kCmdAt] = b;
      crc_ ^= b;
      n_ = 0;
      state_ = buf_[kSizeAt] ? kPayload : kCrc;
      break;
    case kPayload:  // handled above
      break;
    case kCrc:
      state_ = kIdle;
      if (b == crc_) return kFrame;
      buf_[kPayloadAt + n_] = b;
      return bad_crc();
  }
  return kNone;
}

// Out of line and rare. The failed frame's bytes are buf_[0 .. end); bytes a replay has not yet
// reached (a failure within a replay) are moved up behind them, so nothing is skipped.
MspParser::Result MspParser::bad_crc() {
  const uint8_t end = static_cast<uint8_t>(kPayloadAt + n_ + 1);
  uint8_t from = 0;
  while (from < end && buf_[from] != '$') ++from;
  // (A replay left pending by a feed() out of turn is dropped: the copy stays in bounds.)
  const uint8_t rest = rd_ >= end ? static_cast<uint8_t>(end_ - rd_) : 0;
  memmove(buf_ + end, buf_ + rd_, rest);
  rd_ = from;
  end_ = static_cast<uint8_t>(end + rest);
  if (rd_ == end_) rd_ = end_ = 0;  // nothing to parse again
  return kBadCrc;
}

MspParser::Result MspParser::resume() {
  const uint8_t b = buf_[rd_++];
  if (rd_ == end_) rd_ = end_ = 0;
  return feed(b);
}

}  // namespace fc
