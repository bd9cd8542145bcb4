// Pilot commands from the RC channels, evaluated at every RC sample (a PPM frame or a SET_RAW_RC
// frame), MultiWii-style:
//   - stick arming: throttle low (< stick_low_us), roll and pitch centred, yaw right
//     (> stick_high_us), held arm_hold_ms -> arm; the same with yaw left (< stick_low_us) ->
//     disarm. A command fires once per hold: the sticks must leave the position to repeat it.
//   - the ARM box (MSP BOX / SET_BOX: 3 bits per AUX channel for its low, middle and high
//     positions; by default AUX1 high): the box becoming active arms if the throttle is low at
//     that moment; becoming inactive disarms. No bit set: no switch arms.
//   - AUX3: switching it to high starts the trajectory, away from high stops it.
// Switches act on edges only, never on levels: a switch that is already high when RC appears
// (at boot, after a loss, or a receiver appearing or vanishing under a SET_RAW_RC stream) does
// nothing until it is cycled, so an RC loss failsafe is never undone by a switch still in the
// arm position. lost() forgets the positions and the holds.
// AUX2 (attitude / position mode) is a level and read by the setpoint mapping (rc_setpoint.h).
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

enum RcAction : uint8_t {
  kRcNoAction = 0,
  kRcArm = 1,
  kRcDisarm = 2,
  kRcTrajStart = 4,
  kRcTrajStop = 8,
};

// Switch position of a channel: 0 low, 1 middle, 2 high.
inline uint8_t aux_position(uint16_t us) {
  return us > proto::kRcAuxHighUs ? 2 : (us < proto::kRcAuxLowUs ? 0 : 1);
}

// A box is active while any AUX channel is in a position its activation bits name (MultiWii's
// bit 3 * aux + position, AUX1..AUX4).
bool box_active(const uint16_t* ch, uint16_t activate);

class RcCommands {
 public:
  uint8_t update(const uint16_t* ch, uint32_t now_ms, uint16_t arm_box);  // RcAction bits
  void lost();

 private:
  enum Hold : uint8_t { kNoHold, kArmHold, kDisarmHold };
  uint32_t hold_since_ = 0;
  Hold hold_ = kNoHold;
  bool fired_ = false;
  bool known_ = false;  // the switch positions below are from a previous sample
  bool arm_box_ = false, aux3_high_ = false;
};

}  // namespace fc
