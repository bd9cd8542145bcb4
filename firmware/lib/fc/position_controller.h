// Outer loops (paper Fig. 5): the N-frame position error, rotated by the current yaw into the
// heading frame (x forward, y right), becomes the desired pitch and roll. Nose down moves the
// vehicle forward, so desired pitch = -PID_x; right side down moves it right, so desired
// roll = +PID_y. Both are bounded by the loops' out_limit.
#pragma once
#include "pid.h"
#include "types.h"

namespace fc {

void position_control(Pid& pos_x, Pid& pos_y, const State& s, const Setpoint& sp,
                      AttitudeTarget& t);

}  // namespace fc
