// Altitude loop: UZ, the absolute collective pulse, = hover_us feed-forward + PID on altitude.
#pragma once
#include "pid.h"
#include "types.h"

namespace fc {

int16_t altitude_control(Pid& alt, const State& s, int16_t z_target, uint16_t hover_us);

}  // namespace fc
