// The pilot's channels (protocol.toml [rc] order) from two inputs, merged as MultiWii 2.4 does:
//   - the PPM receiver's latest valid frame (ppm_decoder.h);
//   - MSP SET_RAW_RC: each frame replaces the whole override; a channel above 900 us overrides
//     the receiver's, one at or below 900 us leaves that channel to the receiver. The override
//     lapses 125 ms after its last frame (MultiWii: 50 loops of 2.8 ms).
// A channel with neither reads its idle value (sticks 1500, throttle and AUX 1000), also while
// the receiver is lost. RC is live while a valid frame of either kind is at most loss_ms old;
// expired() reports the loss of a live RC once, receiver_expired() that of the receiver.
#pragma once
#include <stdint.h>

#include "failsafe.h"
#include "protocol_gen.h"

namespace fc {

class RcInput {
 public:
  static constexpr uint16_t kOverrideMinUs = 900;  // at or below: the channel is not overridden
  static constexpr uint16_t kOverrideLapseMs = 125;
  static const uint16_t kIdle[proto::kRcChannelCount];

  // kRcChannelCount values. True when the receiver was not live before this frame: its
  // switches may have moved meanwhile.
  bool receiver(const uint16_t* us, uint32_t now_ms);
  void override(const uint16_t* us, uint32_t now_ms);
  bool live(uint32_t now_ms) const { return any_.fresh(now_ms, proto::kRcLossMs); }
  bool expired(uint32_t now_ms) { return any_.expired(now_ms, proto::kRcLossMs); }
  bool receiver_expired(uint32_t now_ms) { return rx_link_.expired(now_ms, proto::kRcLossMs); }
  void channels(uint32_t now_ms, uint16_t* out) const;  // the merged kRcChannelCount values

 private:
  uint16_t rx_[proto::kRcChannelCount] = {};
  uint16_t ovr_[proto::kRcChannelCount] = {};
  Failsafe rx_link_, ovr_link_, any_;
};

}  // namespace fc
