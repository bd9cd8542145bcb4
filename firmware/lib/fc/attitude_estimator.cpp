#include "attitude_estimator.h"

#include "fastmath.h"

namespace fc {
namespace {

// Gains of the filter: kKp pulls the estimate towards the accelerometer (a time constant of
// 1/kKp), kKi integrates the gyro's bias (critically damped near kKi = kKp^2 / 4).
constexpr float kKp = 0.4f;       // rad/s per rad
constexpr float kKi = 0.04f;      // rad/s^2 per rad
constexpr float kAccGate = 0.3f;  // |a|^2 off 1 g^2 by this: the accelerometer not trusted
constexpr float kGyroPerRadS = 16.4f * 180.0f / kPi;  // counts per rad/s (+-2000 deg/s)
constexpr float kAccPerG = 4096.0f;                   // counts per g (+-8 g)
constexpr float kDt = 1.0f / proto::kOnboardRateHz;
constexpr int32_t kOneQ28 = INT32_C(1) << 28;
constexpr int32_t kBiasMax = INT32_C(100) << 24;  // counts Q24: 6 deg/s, beyond any MPU-6050

constexpr int16_t q(float v) { return static_cast<int16_t>(v + 0.5f); }

// The fixed-point scalings: each a 16-bit factor whose product is shifted by 16 (or 8) bits,
// whole-byte shifts being the cheap ones on the AVR.
constexpr int16_t kAngleStep = q(kDt / kGyroPerRadS * 4294967296.0f);  // rate Q8 -> turn Q32, >> 8
constexpr int16_t kPull = q(kKp * kGyroPerRadS / 2.0f);                // e Q25 -> rate Q8
constexpr int16_t kBiasStep = q(kKi * kGyroPerRadS * kDt * 32768.0f);  // e Q25 -> bias Q24
constexpr int16_t kYawStep = q(0.5f / proto::kLsbAngle);               // turn Q32 -> yaw Q15
constexpr int16_t kRateOut = q((1.0f / (kGyroPerRadS * proto::kLsbRate) - 1.0f) * 65536.0f);
constexpr uint32_t kOneG2 = static_cast<uint32_t>(kAccPerG * kAccPerG);
constexpr uint32_t kGate = static_cast<uint32_t>(kAccGate * kOneG2);
constexpr int16_t kWeightSlope = q(32767.0f * 65536.0f / kGate);  // per (dev >> 8), >> 8
constexpr int32_t kPiQ15 = kPiLsb << 15;
static_assert(kPull > 100 && kBiasStep > 1000 && kRateOut > 1000, "factors keep 3 digits");

// a * b / 2^S rounded to nearest (within one unit), S = 8 or 16, from two 16 x 16 -> 32 bit
// products (the AVR's MUL; a 64-bit product costs several times more). The result must fit.
// Inline (~45 cycles; out of line, the call and register moves add ~40, +2 kB of flash saved).
template <uint8_t S>
__attribute__((always_inline)) inline int32_t mul(int32_t a, int16_t b) {
  static_assert(S == 8 || S == 16, "whole-byte shifts only");
  const int32_t hi = mul16(static_cast<int16_t>(static_cast<uint32_t>(a) >> 16), b);
  const int32_t lo = mul16u(static_cast<uint16_t>(a), b);
  return hi * (INT32_C(1) << (16 - S)) + ((lo + (INT32_C(1) << (S - 1))) >> S);
}

// The high half of a Q30 value: Q14, for the 16-bit side of a product.
inline int16_t q14(int32_t v) { return static_cast<int16_t>(v >> 16); }

// atan(z) for z in [0, 1] (Q15), in wire angle units: odd minimax polynomial, |error| < 1e-5.
// Every factor fits 16 bits (z = 1 taken as 32767/32768), so each product is the AVR's cheap
// 16 x 16 -> 32 bit one.
int16_t atan_unit(int32_t z) {
  static const int16_t kC[5] = {683, -2790, 5903, -10823, 32764};  // c9 .. c1, Q15
  const int16_t z1 = z > INT16_MAX ? INT16_MAX : static_cast<int16_t>(z);
  const int16_t z2 = q15_high(mul16(z1, z1));
  int16_t p = kC[0];
  for (uint8_t i = 1; i < 5; ++i) {
    p = static_cast<int16_t>(kC[i] + q15_high(mul16(p, z2)));
  }
  return q15_high(mul16(q15_high(mul16(p, z1)), 10000) + 16384);
}

}  // namespace

// The root's bits from the top, each kept if its trial squares to at most v. Its high byte is
// the root of v's high word (floor(sqrt(v)) >> 8 == floor(sqrt(v >> 16))), found on 8 x 8-bit
// products (one MUL a bit); the low byte on 16 x 16-bit ones (~35 cycles a bit, where 32-bit
// digit-by-digit steps took ~45).
uint32_t isqrt32(uint32_t v) {
  const uint16_t high_word = static_cast<uint16_t>(v >> 16);
  uint8_t high = 0;
  for (uint8_t bit = 0x80; bit; bit >>= 1) {
    const uint8_t trial = high | bit;
    if (static_cast<uint16_t>(trial * trial) <= high_word) high = trial;
  }
  uint16_t root = static_cast<uint16_t>(high << 8);
  for (uint8_t bit = 0x80; bit; bit >>= 1) {
    const uint16_t trial = root | bit;
    if (mul16uu(trial, trial) <= v) root = trial;
  }
  return root;
}

// (n << 15) / d for 0 <= n <= d, d > 0: the quotient is at most 2^15, so 15 steps of long
// division on a 17-bit remainder (~260 cycles) in place of libgcc's 32-bit division (~580).
uint16_t ratio_q15(uint16_t n, uint16_t d) {
  if (n == d) return 32768;
  uint32_t r = n;
  uint16_t q = 0;
  for (uint8_t i = 15; i; --i) {
    r <<= 1;
    q = static_cast<uint16_t>(q << 1);
    if (r >= d) {
      r -= d;
      q |= 1;
    }
  }
  return q;
}

int16_t atan2_lsb(int32_t y, int32_t x) {
  uint32_t ay = y < 0 ? -static_cast<uint32_t>(y) : y, ax = x < 0 ? -static_cast<uint32_t>(x) : x;
  if (ax == 0 && ay == 0) return 0;
  while ((ax | ay) >= (UINT32_C(1) << 16)) {  // the ratio's numerator must fit 31 bits
    ax >>= 1;
    ay >>= 1;
  }
  const uint16_t x16 = static_cast<uint16_t>(ax), y16 = static_cast<uint16_t>(ay);
  int32_t a =
      ay <= ax ? atan_unit(ratio_q15(y16, x16)) : kHalfPiLsb - atan_unit(ratio_q15(x16, y16));
  if (x < 0) a = kPiLsb - a;
  return static_cast<int16_t>(y < 0 ? -a : a);
}

void AttitudeEstimator::update(const int16_t gyro[3], const int16_t acc[3]) {
  // Gravity's direction as the accelerometer sees it: at rest it reads -g along body z.
  const int32_t a[3] = {-static_cast<int32_t>(acc[0]), -static_cast<int32_t>(acc[1]),
                        -static_cast<int32_t>(acc[2])};
  uint32_t a2 = 0;
  for (uint8_t i = 0; i < 3; ++i) a2 += static_cast<uint32_t>(mul16(acc[i], acc[i]));
  if (!initialized_) {
    if (a2 == 0) return;
    const int32_t norm = static_cast<int32_t>(isqrt32(a2));
    for (uint8_t i = 0; i < 3; ++i) g_[i] = (a[i] * 32768 / norm) * 32768;
    initialized_ = true;
    return;
  }
  // The accelerometer's weight, Q15: 1 at 1 g, 0 beyond the gate.
  const uint32_t dev = a2 > kOneG2 ? a2 - kOneG2 : kOneG2 - a2;
  const int16_t w = dev >= kGate
                        ? 0
                        : static_cast<int16_t>(
                              32767 - (mul16(static_cast<int16_t>(dev >> 8), kWeightSlope) >> 8));
  int32_t e[3] = {0, 0, 0};  // a x g, Q25 rad (|a| ~ 1 g where it counts), weighted
  if (w) {
    const int16_t ax = static_cast<int16_t>(a[0]), ay = static_cast<int16_t>(a[1]),
                  az = static_cast<int16_t>(a[2]);
    e[0] = mul<16>(mul<16>(g_[2], ay) - mul<16>(g_[1], az), w);
    e[1] = mul<16>(mul<16>(g_[0], az) - mul<16>(g_[2], ax), w);
    e[2] = mul<16>(mul<16>(g_[1], ax) - mul<16>(g_[0], ay), w);
  }
  int32_t step[3];  // the turn this sample, Q32 rad
  for (uint8_t i = 0; i < 3; ++i) {
    bias_[i] -= mul<16>(e[i], kBiasStep);
    if (bias_[i] > kBiasMax) bias_[i] = kBiasMax;
    if (bias_[i] < -kBiasMax) bias_[i] = -kBiasMax;
    rate_[i] =
        static_cast<int32_t>(gyro[i]) * 256 - ((bias_[i] + 32768) >> 16) + mul<16>(e[i], kPull);
    step[i] = mul<8>(rate_[i], kAngleStep);
  }
  // g' = g x w, then one Newton step back to unit length.
  const int16_t hx = q14(g_[0]), hy = q14(g_[1]), hz = q14(g_[2]);
  const int32_t gx = g_[0] + mul<16>(step[2], hy) - mul<16>(step[1], hz);
  const int32_t gy = g_[1] + mul<16>(step[0], hz) - mul<16>(step[2], hx);
  const int32_t gz = g_[2] + mul<16>(step[1], hx) - mul<16>(step[0], hy);
  const int16_t sx = q14(gx), sy = q14(gy), sz = q14(gz);
  const int32_t norm2 = mul16(sx, sx) + mul16(sy, sy) + mul16(sz, sz);  // Q28
  const int32_t half_err = (kOneQ28 - norm2) * 8;                       // (1 - |g|^2) / 2, Q32
  g_[0] = gx + mul<16>(half_err, sx);
  g_[1] = gy + mul<16>(half_err, sy);
  g_[2] = gz + mul<16>(half_err, sz);
  // No magnetometer: yaw is the integrated z rate (small-angle, as near level).
  yaw_ += mul<16>(step[2], kYawStep);
  if (yaw_ > kPiQ15) yaw_ -= 2 * kPiQ15;
  if (yaw_ < -kPiQ15) yaw_ += 2 * kPiQ15;
}

void AttitudeEstimator::write(State& s) const {
  const int32_t gy = shr15(g_[1]), gz = shr15(g_[2]);
  s.roll = atan2_lsb(gy, gz);
  // |gy|, |gz| <= 46340 wherever gy^2 + gz^2 fits: the unsigned 16-bit products are exact
  const uint16_t uy = static_cast<uint16_t>(gy < 0 ? -gy : gy);
  const uint16_t uz = static_cast<uint16_t>(gz < 0 ? -gz : gz);
  const uint32_t horizontal2 = mul16uu(uy, uy) + mul16uu(uz, uz);
  s.pitch = atan2_lsb(-shr15(g_[0]), static_cast<int32_t>(isqrt32(horizontal2)));
  s.yaw = static_cast<int16_t>(round_q15(yaw_));
  int32_t out[3];
  for (uint8_t i = 0; i < 3; ++i) {
    const int32_t counts = (rate_[i] + 128) >> 8;
    out[i] = counts + mul<16>(counts, kRateOut);
  }
  s.p = sat16(out[0]);
  s.q = sat16(out[1]);
  s.r = sat16(out[2]);
}

}  // namespace fc
