#include "msp_parser.h"

namespace fc {

MspParser::Result MspParser::feed(uint8_t b) {
  if (state_ == kPayload) {  // most bytes: kept off the switch's jump table
    buf_[n_++] = b;
    crc_ ^= b;
    if (n_ == size_) state_ = kCrc;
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
      size_ = crc_ = b;
      state_ = kCmd;
      break;
    case kCmd:
      cmd_ = b;
      crc_ ^= b;
      n_ = 0;
      state_ = size_ ? kPayload : kCrc;
      break;
    case kPayload:  // handled above
      break;
    case kCrc:
      state_ = kIdle;
      return b == crc_ ? kFrame : kBadCrc;
  }
  return kNone;
}


}  // namespace fc
