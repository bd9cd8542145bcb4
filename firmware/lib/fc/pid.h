// PID with the derivative on the measurement: out = kp*e + I - kd*rate, where e = setpoint -
// measurement and rate is the measured derivative of the measurement as the state carries it
// (HIL rates and velocities are telemetered, so nothing is differenced and setpoint steps cause
// no derivative kick). I integrates ki*dt*e, clamped to +-i_limit; out is clamped to
// +-out_limit.
//
// Inputs and output are wire units. configure() folds the unit scalings and ki*dt into each
// gain and turns it into a 16-bit mantissa with its own binary exponent, so update() is three
// 16x16-bit multiplies and shifts: a float PID costs ~1200 AVR cycles, this one ~600, and it
// stays within an output LSB of the float result (test_pid.cpp).
#pragma once
#include <stdint.h>

#include "fastmath.h"
#include "types.h"

namespace fc {

class Pid {
 public:
  // err_lsb, rate_lsb: SI value of one input LSB; out_lsb: SI value of one output unit.
  // Gains must pass gains_valid() (config.h), which keeps every one of them representable.
  void configure(const Gains& g, float dt, float err_lsb, float rate_lsb, float out_lsb);
  // An error beyond int16 saturates. Inline into the controllers (six per HIL cycle): out of
  // line, each call saved and restored twelve registers.
  __attribute__((always_inline)) int16_t update(int32_t error, int16_t rate) {
    const int16_t e = sat16(error);
    integ_ = clamp32(integ_ + mul16(ki_.mantissa, e), i_limit_);
    const int32_t out = shift_round(mul16(kp_.mantissa, e), kp_.shift) +
                        shift_round(integ_, ki_.shift) -
                        shift_round(mul16(kd_.mantissa, rate), kd_.shift);
    return static_cast<int16_t>(clamp32(out, out_limit_));
  }
  void reset() { integ_ = 0; }
  float integrator() const;  // in output units

 private:
  // v / 2^s rounded to nearest. avr-gcc turns a variable 32-bit shift into a bit loop, so whole
  // bytes go first, and the remaining bits in a loop tested at its end (7 cycles a bit, not 9).
  __attribute__((always_inline)) static int32_t shift_round(int32_t v, uint8_t s) {
    if (s == 0) return v;
    --s;
    if (s & 16) v >>= 16;
    if (s & 8) v >>= 8;
    s &= 7;
    if (s) {
      do {
        v >>= 1;
      } while (--s);
    }
    return (v + 1) >> 1;
  }
  static int32_t clamp32(int32_t v, int32_t limit) {
    return v > limit ? limit : (v < -limit ? -limit : v);
  }

  struct Term {  // value = mantissa * x / 2^shift
    int16_t mantissa;
    uint8_t shift;
  };
  Term kp_ = {0, 0}, kd_ = {0, 0}, ki_ = {0, 0};  // ki_ in integrator units per error LSB
  int32_t integ_ = 0, i_limit_ = 0;               // integrator units: output / 2^ki_.shift
  int16_t out_limit_ = 0;
};

}  // namespace fc
