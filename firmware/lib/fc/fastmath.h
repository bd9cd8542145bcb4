// Integer helpers for the HIL control path. The ATmega2560 has no FPU: sinf/cosf cost ~1800
// cycles and a float division ~500 (avr-gcc's soft float), so the yaw rotation uses a Q15
// quarter-wave table with linear interpolation (|error| < 4e-4).
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

constexpr float kPi = 3.14159265f;
constexpr int32_t kPiLsb = static_cast<int32_t>(kPi / proto::kLsbAngle + 0.5f);  // pi, angle LSB
constexpr int32_t kHalfPiLsb = kPiLsb / 2;

inline int16_t sat16(int32_t v) {
  return v > INT16_MAX ? INT16_MAX : (v < -INT16_MAX ? -INT16_MAX : static_cast<int16_t>(v));
}

inline float clampf(float v, float limit) { return v > limit ? limit : (v < -limit ? -limit : v); }

// A Q15 product back to integer units, rounded: (v + 2^14) >> 15, v + 2^14 within int32.
// avr-gcc shifts a 32-bit value by 15 one bit at a time (~105 cycles); this is the high word
// doubled plus bit 15, the same value for every v.
inline int32_t round_q15(int32_t v) {
  v += 0x4000;
  return static_cast<int32_t>(static_cast<int16_t>(v >> 16)) * 2 +
         (static_cast<uint16_t>(v) >> 15);
}

// Nearest integer; v must fit int16.
inline int16_t round16(float v) { return static_cast<int16_t>(v < 0.0f ? v - 0.5f : v + 0.5f); }

// Wraps an angle difference in (-2pi, 2pi) into [-pi, pi].
inline int32_t wrap_pi(int32_t a) {
  return a > kPiLsb ? a - 2 * kPiLsb : (a < -kPiLsb ? a + 2 * kPiLsb : a);
}

// sin and cos of an angle in angle LSB within [-pi, pi], in Q15 (32767 = 1.0).
int16_t sin_q15(int16_t angle);
int16_t cos_q15(int16_t angle);

}  // namespace fc
