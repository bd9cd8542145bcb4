#include "fastmath.h"

namespace fc {
namespace {

// 32767 * sin(k * pi / 64), k = 0..32: a quarter wave in 32 segments.
const int16_t kSinTable[33] = {0,     1608,  3212,  4808,  6393,  7962,  9512,  11039, 12539,
                               14010, 15446, 16846, 18204, 19519, 20787, 22005, 23170, 24279,
                               25329, 26319, 27245, 28105, 28898, 29621, 30273, 30852, 31356,
                               31785, 32137, 32412, 32609, 32728, 32767};

// Angle LSB -> table position in 1/256 segments, as a 16x16 multiply and a byte shift.
constexpr uint32_t kSegmentScale =
    static_cast<uint32_t>(32.0f * 256.0f * 65536.0f / kHalfPiLsb + 0.5f);

}  // namespace

int16_t sin_q15(int16_t angle) {
  const bool negative = angle < 0;
  uint16_t a = static_cast<uint16_t>(negative ? -angle : angle);
  if (a > kHalfPiLsb) a = static_cast<uint16_t>(kPiLsb - a);  // sin(pi - a) = sin(a)
  const uint16_t t =
      static_cast<uint16_t>((static_cast<uint32_t>(a) * kSegmentScale + 0x8000) >> 16);
  const uint8_t i = static_cast<uint8_t>(t >> 8);
  int16_t s = kSinTable[32];
  if (i < 32) {
    const int16_t lo = kSinTable[i];
    const int32_t step =
        mul16(static_cast<int16_t>(kSinTable[i + 1] - lo), static_cast<int16_t>(t & 0xFF));
    s = static_cast<int16_t>(lo + (step >> 8));
  }
  return negative ? static_cast<int16_t>(-s) : s;
}

int16_t cos_q15(int16_t angle) {
  return sin_q15(static_cast<int16_t>(wrap_pi(static_cast<int32_t>(angle) + kHalfPiLsb)));
}

}  // namespace fc
