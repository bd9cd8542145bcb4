#include "pid.h"

#include "fastmath.h"

namespace fc {
namespace {

constexpr uint8_t kMaxShift = 30;
constexpr float kMaxMantissa = 32767.0f;
constexpr float kMaxInteg = 1073741824.0f;  // 2^30: integrator + one step stays inside int32

// The largest shift <= limit at which g * 2^shift still fits the mantissa.
uint8_t fit_shift(float g, uint8_t limit) {
  uint8_t s = 0;
  float scaled = g;
  while (s < limit && scaled * 2.0f <= kMaxMantissa) {
    scaled *= 2.0f;
    ++s;
  }
  return s;
}

float pow2(uint8_t s) {
  float v = 1.0f;
  while (s--) v *= 2.0f;
  return v;
}

}  // namespace

void Pid::configure(const Gains& g, float dt, float err_lsb, float rate_lsb, float out_lsb) {
  const float kp = g.kp * err_lsb / out_lsb, kd = g.kd * rate_lsb / out_lsb;
  const float kidt = g.ki * dt * err_lsb / out_lsb, i_limit = g.i_limit / out_lsb;
  const uint8_t kp_shift = fit_shift(kp, kMaxShift), kd_shift = fit_shift(kd, kMaxShift);
  kp_ = Term{static_cast<int16_t>(kp * pow2(kp_shift) + 0.5f), kp_shift};
  kd_ = Term{static_cast<int16_t>(kd * pow2(kd_shift) + 0.5f), kd_shift};
  // The integrator's resolution is bounded by the mantissa and by i_limit fitting 2^30 units.
  const float old = integrator();
  uint8_t ki_shift = fit_shift(kidt, kMaxShift);
  while (ki_shift > 0 && i_limit * pow2(ki_shift) > kMaxInteg) --ki_shift;
  const float unit = pow2(ki_shift);
  ki_ = Term{static_cast<int16_t>(kidt * unit + 0.5f), ki_shift};
  i_limit_ = static_cast<int32_t>(i_limit * unit);
  // Retuning keeps the integrator, clamped in float first: a finer unit can scale it past int32
  // (a float -> int conversion out of range is undefined; the fuzzer found one).
  const float kept = old * unit;
  integ_ = kept >= i_limit_ ? i_limit_ : kept <= -i_limit_ ? -i_limit_ : static_cast<int32_t>(kept);
  const float out_limit = g.out_limit / out_lsb + 0.5f;
  out_limit_ = out_limit < INT16_MAX ? static_cast<int16_t>(out_limit) : INT16_MAX;
}

float Pid::integrator() const { return static_cast<float>(integ_) / pow2(ki_.shift); }

}  // namespace fc
