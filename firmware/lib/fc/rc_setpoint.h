// The setpoint the sticks command when RC is the setpoint source (protocol.toml [rc]). A stick's
// deflection from 1500 us, less the deadband, scales linearly to its maximum at +-500 us.
//   mode       AUX2 high (> aux_high_us): position mode, else attitude mode.
//   yaw        heading hold: the yaw stick commands a yaw rate (right = nose right, +r, up to
//              yaw_rate_max); the yaw setpoint integrates it, wrapped to +-pi. Not with the
//              throttle low (< stick_low_us), where yaw is the arming stick.
//   z          throttle 1000..2000 us -> altitude 0..alt_max (z = -altitude): altitude hold, in
//              both modes. Without an altitude measurement (source onboard) the throttle is
//              the collective instead: 1000..2000 us -> motor_idle_us..motor_max_us.
//   attitude   roll stick right -> roll right (+), pitch stick forward (high) -> nose down
//              (-pitch), up to tilt_max.
//   position   the roll and pitch sticks are offsets (up to offset_max) from an anchor, forward
//              and right along the commanded heading; the anchor is the measured x, y when
//              position mode engages (or at arming). Centred sticks hold the anchor.
// While disarmed the heading and anchor follow the vehicle (reset()), so arming never yaws
// or translates it.
#pragma once
#include <stdint.h>

#include "types.h"

namespace fc {

// Q16 scale that maps a full deflection (500 us less the deadband) to max.
constexpr int32_t stick_scale(uint16_t max) {
  return static_cast<int32_t>(
      (static_cast<uint32_t>(max) * 65536u + (500u - proto::kRcDeadbandUs) / 2) /
      (500u - proto::kRcDeadbandUs));
}
// Deflection of a stick from centre, deadband removed, times a stick_scale(): -max..max.
int16_t stick(uint16_t us, int32_t scale);
// Throttle 1000..2000 us (clamped) -> altitude 0..alt_max in pos LSB (up positive).
int16_t throttle_altitude(uint16_t us);
// Throttle 1000..2000 us (clamped) -> collective idle_us..max_us.
uint16_t throttle_collective(uint16_t us, uint16_t idle_us, uint16_t max_us);

class RcSetpoint {
 public:
  void reset(const State& s);
  // One RC sample. z_measured: false with source onboard (throttle = collective).
  void update(const uint16_t* ch, const State& s, uint32_t now_ms, bool z_measured,
              uint16_t idle_us, uint16_t max_us, Setpoint& out);
  int16_t heading() const { return yaw_; }
  void set_heading(int16_t yaw) {  // MSP SET_HEAD (angle LSB, within +-pi)
    yaw_ = yaw;
    yaw_rest_ = 0;
  }

 private:
  uint32_t last_ms_ = 0;
  int16_t yaw_ = 0, anchor_x_ = 0, anchor_y_ = 0;
  int16_t yaw_rest_ = 0;  // the yaw integration's remainder, in 1e-2 angle LSB
  bool position_ = false, started_ = false;
};

}  // namespace fc
