#include "rc_commands.h"

namespace fc {

bool box_active(const uint16_t* ch, uint16_t activate) {
  for (uint8_t aux = 0; aux < 4; ++aux) {
    if (activate & (1u << (3 * aux + aux_position(ch[proto::kRcAux1 + aux])))) return true;
  }
  return false;
}

uint8_t RcCommands::update(const uint16_t* ch, uint32_t now_ms, uint16_t arm_box) {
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

  const bool arm = box_active(ch, arm_box), aux3 = aux_position(ch[kRcAux3]) == 2;
  if (known_) {
    if (arm && !arm_box_ && throttle_low) act |= kRcArm;
    if (!arm && arm_box_) act |= kRcDisarm;
    if (aux3 && !aux3_high_) act |= kRcTrajStart;
    if (!aux3 && aux3_high_) act |= kRcTrajStop;
  }
  known_ = true;
  arm_box_ = arm;
  aux3_high_ = aux3;
  return act;
}

void RcCommands::lost() {
  hold_ = kNoHold;
  fired_ = false;
  known_ = false;
}

}  // namespace fc
