// Inner loops (paper Fig. 5): UR, UP, UY in us from the roll, pitch and yaw errors, with the
// measured body rates p, q, r as the derivative terms.
#pragma once
#include "pid.h"
#include "types.h"

namespace fc {

void attitude_control(Pid& roll, Pid& pitch, Pid& yaw, const State& s, const AttitudeTarget& t,
                      Control& u);

}  // namespace fc
