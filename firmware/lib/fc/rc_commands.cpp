#include "rc_commands.h"

namespace fc {

uint8_t RcCommands::update(const uint16_t* ch, uint32_t now_ms) {
  using namespace proto;
  const bool throttle_low = ch[kRcThrottle] < kRcStickLowUs;
  const bool centred = ch[kRcRoll] >= kRcStickLowUs && ch[kRcRoll] <= kRcStickHighUs &&
                       ch[kRcPitch] >= kRcStickLowUs && ch[kRcPitch] <= kRcStickHighUs;
  Hold hold = kNoHold;
  if (throttle_low && centred) {
    if (ch[kRcYaw] > kRcStickHighUs) hold = kArmHold;
    if (ch[kRcYaw] < kRcStickLowUs) hold = kDisarmHold;
  }
  uint8_t act = kRcNoAction;
  if (hold != hold_) {
    hold_ = hold;
    hold_since_ = now_ms;
    fired_ = false;
  } else if (hold != kNoHold && !fired_ && now_ms - hold_since_ >= kRcArmHoldMs) {
    fired_ = true;
    act |= hold == kArmHold ? kRcArm : kRcDisarm;
  }

  const bool aux1 = aux_position(ch[kRcAux1]) == 2, aux3 = aux_position(ch[kRcAux3]) == 2;
  if (known_) {
    if (aux1 && !aux1_high_ && throttle_low) act |= kRcArm;
    if (!aux1 && aux1_high_) act |= kRcDisarm;
    if (aux3 && !aux3_high_) act |= kRcTrajStart;
    if (!aux3 && aux3_high_) act |= kRcTrajStop;
  }
  known_ = true;
  aux1_high_ = aux1;
  aux3_high_ = aux3;
  return act;
}

void RcCommands::lost() {
  hold_ = kNoHold;
  fired_ = false;
  known_ = false;
}

}  // namespace fc
