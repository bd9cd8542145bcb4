// The nested controller of paper Fig. 5 with Crazyflie-style setpoint modes. Attitude mode:
// roll, pitch, yaw and z setpoints, position loops off. Position mode: x, y, z and yaw
// setpoints; the position loops make the roll and pitch targets. A setpoint's collective_us
// (types.h) bypasses the altitude loop.
#pragma once
#include "pid.h"
#include "types.h"

namespace fc {

class Controller {
 public:
  // dt: the control period the integrators assume (1 / state rate).
  void configure(uint8_t loop, const Gains& g, float dt);
  void reset();           // all integrators (on arm)
  void reset_position();  // the outer loops' integrators (on entering position mode)
  Control update(const State& s, const Setpoint& sp, uint16_t hover_us);

  const AttitudeTarget& target() const { return target_; }
  const Pid& pid(uint8_t loop) const { return pid_[loop]; }

 private:
  Pid pid_[proto::kLoopCount];  // indexed by proto::Loop
  AttitudeTarget target_ = {};  // what the inner loops tracked last (for telemetry)
};

}  // namespace fc
