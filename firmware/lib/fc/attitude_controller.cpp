#include "attitude_controller.h"

#include "fastmath.h"

namespace fc {

void attitude_control(Pid& roll, Pid& pitch, Pid& yaw, const State& s, const AttitudeTarget& t,
                      Control& u) {
  u.ur = roll.update(static_cast<int32_t>(t.roll) - s.roll, s.p);
  u.up = pitch.update(static_cast<int32_t>(t.pitch) - s.pitch, s.q);
  // Wrapped, so a target across +-pi turns the short way.
  u.uy = yaw.update(wrap_pi(static_cast<int32_t>(t.yaw) - s.yaw), s.r);
}

}  // namespace fc
