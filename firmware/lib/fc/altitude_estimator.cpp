#include "altitude_estimator.h"

#include <math.h>

#include "fastmath.h"
#include "protocol_gen.h"

namespace fc {
namespace {

constexpr float kOmega = 1.0f;  // rad/s, the error poles: 1.5 doubles the climb rate's noise
// Gains per millisecond since the previous pressure sample, Q16.
constexpr int32_t kK1 = static_cast<int32_t>(3.0f * kOmega * 1e-3f * 65536.0f + 0.5f);
constexpr int32_t kK2 = static_cast<int32_t>(3.0f * kOmega * kOmega * 1e-3f * 65536.0f + 0.5f);
constexpr int32_t kK3 = static_cast<int32_t>(kOmega * kOmega * kOmega * 1e-3f * 65536.0f + 0.5f);
// One sample's noise (1.2 Pa RMS, 10 cm) would offset the origin; 32 of them, 1.8 cm.
constexpr uint8_t kReferenceSamples = 32;
constexpr uint8_t kElapsedMax = 32;  // a longer gap counts as this (the products fit)
constexpr int32_t kInnovationMax = INT32_C(2) << 16;  // 2 m: a larger one is a glitch
constexpr int32_t kPressureSpan = INT32_C(1) << 18;   // Pa / 16 off the reference: ~1.3 km
// One IMU period as a 16-bit factor, >> 15: 131 / 32768 is 1 / 250 less 0.05 %.
constexpr int32_t kDtQ15 = 131;
static_assert(proto::kOnboardRateHz == 250, "kDtQ15 is one IMU period");
constexpr int32_t kOneGCounts = 4096;    // +-8 g range
constexpr int32_t kCountsToQ16 = 10042;  // 9.80665 / 4096 m/s^2 per count x 2^16, >> 6

int32_t clamp(int32_t v, int32_t lim) { return v > lim ? lim : v < -lim ? -lim : v; }

// Q16 x dt, rounded. The shifts are fastmath's: a plain >> 15 or >> 13 of an int32 is a bit
// loop (~100 cycles), four of each per IMU sample.
int32_t per_sample(int32_t v) { return round_q15(v * kDtQ15); }

// Q16 metres (or m/s) to wire mm (mm/s), N-frame down.
int16_t down_mm(int32_t up_q16) { return sat16(-shr_words<13>(up_q16 * 125 + (1 << 12))); }

}  // namespace

void AltitudeEstimator::baro(int32_t pressure_x16, uint8_t elapsed_ms) {
  if (!ready_) {  // the reference: the mean of the first samples, then the slope there, once
    p_ref_ += pressure_x16;
    if (++averaged_ < kReferenceSamples) return;
    p_ref_ /= kReferenceSamples;
    const float slope =
        44330.77f * 0.190263f / 101325.0f * powf(p_ref_ / (16.0f * 101325.0f), 0.190263f - 1.0f);
    slope_ = static_cast<int16_t>(slope / 16.0f * 1048576.0f + 0.5f);
    ready_ = true;
    return;
  }
  const int32_t dp = clamp(p_ref_ - pressure_x16, kPressureSpan);
  const int32_t h_baro = (dp * slope_ + 8) >> 4;
  const int32_t e = clamp(h_baro - h_, kInnovationMax);
  const int32_t ms = elapsed_ms > kElapsedMax ? kElapsedMax : elapsed_ms;
  h_ += (e * (kK1 * ms)) >> 16;
  v_ += (e * (kK2 * ms)) >> 16;
  b_ -= (e * (kK3 * ms)) >> 16;
}

void AltitudeEstimator::imu(const int16_t acc[3], const int32_t gravity_q30[3]) {
  if (!ready_) return;
  int32_t along = 0;  // specific force along gravity, counts Q14
  for (uint8_t i = 0; i < 3; ++i) {
    along += static_cast<int32_t>(acc[i]) * static_cast<int16_t>(gravity_q30[i] >> 16);
  }
  // At rest the accelerometer reads -1 g along gravity: climb acceleration = -along - 1 g.
  const int32_t counts = -((along + (1 << 13)) >> 14) - kOneGCounts;
  const int32_t a = (counts * kCountsToQ16 + 32) >> 6;
  v_ += per_sample(a - b_);
  h_ += per_sample(v_);
}

int16_t AltitudeEstimator::z() const { return down_mm(h_ - zero_); }

int16_t AltitudeEstimator::vz() const { return down_mm(v_); }

}  // namespace fc
