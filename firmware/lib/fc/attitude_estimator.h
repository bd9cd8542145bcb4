// Onboard attitude estimate from the MPU-6050's raw counts, all in fixed point (the ATmega2560
// has no FPU): a Mahony-style nonlinear complementary filter on the gravity direction.
//
// The estimate is g, gravity's direction in body axes (x forward, y right, z down; (0, 0, 1)
// level). Each sample it turns with the bias-corrected gyro, g' = g x w, and the accelerometer's
// gravity direction a pulls it: the error e = a x g adds kp e to the rate (the proportional
// pull) and, integrated with ki, estimates the gyro's bias. The accelerometer is trusted less
// the further its magnitude is from 1 g (the vehicle accelerating): the weight falls linearly
// from 1 at 1 g to 0 at |a|^2 = 1 +- kAccGate. Roll and pitch come from g through an integer
// atan2; yaw is the integrated, bias-corrected z rate (no magnetometer: the bias is estimated
// on the axes gravity makes observable, so z only once tilted).
#pragma once
#include <stdint.h>

#include "types.h"

namespace fc {

class AttitudeEstimator {
 public:
  // gyro and acc: the chip's counts already in body axes (+-2000 deg/s, +-8 g ranges), one
  // sample at proto::kOnboardRateHz.
  void update(const int16_t gyro[3], const int16_t acc[3]);
  // roll, pitch, yaw and p, q, r in wire units; the other fields are left alone.
  void write(State& s) const;
  // Gravity's direction in body axes, Q30 (unit length): level is (0, 0, 2^30).
  const int32_t* gravity() const { return g_; }
  // The gyro bias estimate, in gyro counts x 2^24 (body axes).
  const int32_t* bias() const { return bias_; }

 private:
  int32_t g_[3] = {0, 0, 0};     // gravity's direction, Q30
  int32_t bias_[3] = {0, 0, 0};  // gyro counts, Q24
  int32_t rate_[3] = {0, 0, 0};  // bias-corrected rate plus the accelerometer's pull, counts Q8
  int32_t yaw_ = 0;              // wire angle units, Q15
  bool initialized_ = false;
};

// atan2(y, x) in wire angle units; |error| < 1e-4 rad.
int16_t atan2_lsb(int32_t y, int32_t x);
// (n << 15) / d, exact, for 0 <= n <= d, d > 0.
uint16_t ratio_q15(uint16_t n, uint16_t d);
// floor(sqrt(v)).
uint32_t isqrt32(uint32_t v);

}  // namespace fc
