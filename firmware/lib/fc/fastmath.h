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

// 16 x 16 -> 32 bit products. avr-gcc calls libgcc for each one (three helpers and the register
// moves around them, ~40 cycles); inline, the hardware multiplier's MUL, MULS and MULSU take
// 17 (signed) or 14 (unsigned x signed). Elsewhere they are the plain products.
// Both: lo*lo unsigned into bytes 0-1, hi*hi into bytes 2-3, then the cross terms added at
// byte 1, a signed one (MULSU leaves its sign in carry) first sign-extended into byte 3.
#define QH_MUL_LOW "clr %[z]\n\tmul %A[a], %A[b]\n\tmovw %A[p], r0\n\t"
#define QH_MUL_ADD_CROSS "add %B[p], r0\n\tadc %C[p], r1\n\tadc %D[p], %[z]\n\t"
#define QH_MUL_SIGNED_CROSS "sbc %D[p], %[z]\n\t" QH_MUL_ADD_CROSS
#define QH_MUL_HIGH_B_LOW_A "mulsu %B[b], %A[a]\n\t" QH_MUL_SIGNED_CROSS "clr r1"

__attribute__((always_inline)) inline int32_t mul16(int16_t a, int16_t b) {
#ifdef __AVR_HAVE_MUL__
  int32_t p;
  uint8_t zero;
  asm(QH_MUL_LOW
      "muls %B[a], %B[b]\n\tmovw %C[p], r0\n\t"
      "mulsu %B[a], %A[b]\n\t" QH_MUL_SIGNED_CROSS QH_MUL_HIGH_B_LOW_A
      : [p] "=&r"(p), [z] "=&r"(zero)
      : [a] "a"(a), [b] "a"(b));
  return p;
#else
  return static_cast<int32_t>(a) * b;
#endif
}

// Unsigned a, signed b: a's high byte times b's is signed x unsigned, a's times b's low byte
// unsigned.
__attribute__((always_inline)) inline int32_t mul16u(uint16_t a, int16_t b) {
#ifdef __AVR_HAVE_MUL__
  int32_t p;
  uint8_t zero;
  asm(QH_MUL_LOW
      "mulsu %B[b], %B[a]\n\tmovw %C[p], r0\n\t"
      "mul %B[a], %A[b]\n\t" QH_MUL_ADD_CROSS QH_MUL_HIGH_B_LOW_A
      : [p] "=&r"(p), [z] "=&r"(zero)
      : [a] "a"(a), [b] "a"(b));
  return p;
#else
  return static_cast<int32_t>(a) * b;
#endif
}

// Both unsigned: four unsigned products, the cross terms carried into the high word.
__attribute__((always_inline)) inline uint32_t mul16uu(uint16_t a, uint16_t b) {
#ifdef __AVR_HAVE_MUL__
  uint32_t p;
  uint8_t zero;
  asm(QH_MUL_LOW
      "mul %B[a], %B[b]\n\tmovw %C[p], r0\n\t"
      "mul %B[a], %A[b]\n\t" QH_MUL_ADD_CROSS "mul %B[b], %A[a]\n\t" QH_MUL_ADD_CROSS "clr r1"
      : [p] "=&r"(p), [z] "=&r"(zero)
      : [a] "r"(a), [b] "r"(b));
  return p;
#else
  return static_cast<uint32_t>(a) * b;
#endif
}

// The high 16 bits of a Q15 product's 31: (int16_t)(v >> 15). avr-gcc shifts an int32 by 15 one
// bit at a time (~75 cycles); this is one left shift and the high word.
inline int16_t q15_high(int32_t v) {
  return static_cast<int16_t>((static_cast<uint32_t>(v) << 1) >> 16);
}

// v >> N (floor) for 8 < N < 16. avr-gcc shifts a 32-bit value by a constant one bit at a
// time (~105 cycles for 15); this is the high word times 2^(16 - N) plus the low word's top
// bits, the same value for every v.
template <uint8_t N>
inline int32_t shr_words(int32_t v) {
  static_assert(N > 8 && N < 16, "a shift within the low word");
  return static_cast<int32_t>(static_cast<int16_t>(v >> 16)) * (INT32_C(1) << (16 - N)) +
         (static_cast<uint16_t>(v) >> N);
}

inline int32_t shr15(int32_t v) { return shr_words<15>(v); }

// A Q15 product back to integer units, rounded: (v + 2^14) >> 15, v + 2^14 within int32.
inline int32_t round_q15(int32_t v) { return shr15(v + 0x4000); }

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
