// Power distribution: paper Eq. 12 for the plus-configuration quad (motor 1 rear, 2 right,
// 3 left, 4 front; 2 and 3 spin CCW). With uz the absolute collective (types.h), Eq. 12's
// "UZ + PWMmin" is uz:
//   PWM1 = -UY - UP      + uz
//   PWM2 = +UY      - UR + uz
//   PWM3 = +UY      + UR + uz
//   PWM4 = -UY + UP      + uz
// Saturation keeps attitude authority: the collective moves first so the four pulses fit
// [idle_us, max_us]; only if their spread still does not fit is the differential part scaled.
#pragma once
#include <stdint.h>

#include "types.h"

namespace fc {

// Written into out: returned by value, the struct was copied three times on its way to the ESCs.
void mix(const Control& u, uint16_t idle_us, uint16_t max_us, Motors& out);
Motors motors_off(uint16_t min_us);  // disarmed / failsafe: every ESC at its minimum command

}  // namespace fc
