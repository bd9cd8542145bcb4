#include "rc_input.h"

#include <string.h>

namespace fc {

static_assert(proto::kRcThrottle == 3 && proto::kRcAux1 == 4, "kIdle follows [rc] channels");
const uint16_t RcInput::kIdle[proto::kRcChannelCount] = {1500, 1500, 1500, 1000,
                                                         1000, 1000, 1000, 1000};

bool RcInput::receiver(const uint16_t* us, uint32_t now_ms) {
  const bool acquired = !rx_link_.fresh(now_ms, proto::kRcLossMs);
  memcpy(rx_, us, sizeof rx_);
  rx_link_.feed(now_ms);
  any_.feed(now_ms);
  return acquired;
}

void RcInput::override(const uint16_t* us, uint32_t now_ms) {
  memcpy(ovr_, us, sizeof ovr_);
  ovr_link_.feed(now_ms);
  any_.feed(now_ms);
}

void RcInput::channels(uint32_t now_ms, uint16_t* out) const {
  const uint16_t* base = rx_link_.fresh(now_ms, proto::kRcLossMs) ? rx_ : kIdle;
  const bool ovr = ovr_link_.fresh(now_ms, kOverrideLapseMs);
  for (uint8_t i = 0; i < proto::kRcChannelCount; ++i) {
    out[i] = ovr && ovr_[i] > kOverrideMinUs ? ovr_[i] : base[i];
  }
}

}  // namespace fc
