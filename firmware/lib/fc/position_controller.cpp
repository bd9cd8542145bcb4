#include "position_controller.h"

#include "fastmath.h"

namespace fc {
namespace {

// Heading frame = N frame turned by yaw: x_h = c x + s y, y_h = -s x + c y (Q15 c, s, rounded).
__attribute__((always_inline)) inline int16_t heading_x(int16_t c, int16_t s, int16_t x,
                                                        int16_t y) {
  return sat16(round_q15(mul16(c, x) + mul16(s, y)));
}
__attribute__((always_inline)) inline int16_t heading_y(int16_t c, int16_t s, int16_t x,
                                                        int16_t y) {
  return sat16(round_q15(mul16(c, y) - mul16(s, x)));
}

}  // namespace

void position_control(Pid& pos_x, Pid& pos_y, const State& s, const Setpoint& sp,
                      AttitudeTarget& t) {
  const int16_t c = cos_q15(s.yaw), sn = sin_q15(s.yaw);
  const int16_t ex = sat16(static_cast<int32_t>(sp.x) - s.x);
  const int16_t ey = sat16(static_cast<int32_t>(sp.y) - s.y);
  // Outputs are in angle LSB, bounded by out_limit (<= 1.5 rad, config.cpp).
  t.pitch =
      static_cast<int16_t>(-pos_x.update(heading_x(c, sn, ex, ey), heading_x(c, sn, s.vx, s.vy)));
  t.roll = pos_y.update(heading_y(c, sn, ex, ey), heading_y(c, sn, s.vx, s.vy));
}

}  // namespace fc
