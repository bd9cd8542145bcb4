#include "complementary_filter.h"

#include <math.h>

#include "fastmath.h"

namespace fc {
namespace {

float wrap(float a) { return a > kPi ? a - 2.0f * kPi : (a < -kPi ? a + 2.0f * kPi : a); }

}  // namespace

void ComplementaryFilter::update(const float gyro[3], const float acc[3], float dt) {
  for (uint8_t i = 0; i < 3; ++i) rate_[i] = gyro[i];
  // Gravity's direction: at rest the accelerometer reads -g along body z rotated by the attitude.
  const float acc_roll = atan2f(-acc[1], -acc[2]);
  const float acc_pitch = atan2f(acc[0], sqrtf(acc[1] * acc[1] + acc[2] * acc[2]));
  if (!initialized_) {
    roll_ = acc_roll;
    pitch_ = acc_pitch;
    initialized_ = true;
    return;
  }
  // Small-angle Euler rates (roll' = p, pitch' = q, yaw' = r): the accelerometer term corrects
  // the coupling error near level, where a flight controller flies.
  roll_ = wrap(roll_ + gyro[0] * dt);
  pitch_ += gyro[1] * dt;
  yaw_ = wrap(yaw_ + gyro[2] * dt);  // no magnetometer: yaw is the integrated rate
  const float g2 = acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2];
  if (g2 > (1.0f - kAccGate) * (1.0f - kAccGate) && g2 < (1.0f + kAccGate) * (1.0f + kAccGate)) {
    const float k = dt / (kTau + dt);
    roll_ += k * wrap(acc_roll - roll_);
    pitch_ += k * (acc_pitch - pitch_);
  }
  if (pitch_ > 0.5f * kPi) pitch_ = 0.5f * kPi;
  if (pitch_ < -0.5f * kPi) pitch_ = -0.5f * kPi;
}

void ComplementaryFilter::write(State& s) const {
  constexpr float kAngle = 1.0f / proto::kLsbAngle, kRate = 1.0f / proto::kLsbRate;
  constexpr float kRateMax = INT16_MAX * proto::kLsbRate;  // the wire's range; the gyro's is wider
  s.roll = round16(roll_ * kAngle);
  s.pitch = round16(pitch_ * kAngle);
  s.yaw = round16(yaw_ * kAngle);
  s.p = round16(clampf(rate_[0], kRateMax) * kRate);
  s.q = round16(clampf(rate_[1], kRateMax) * kRate);
  s.r = round16(clampf(rate_[2], kRateMax) * kRate);
}

}  // namespace fc
