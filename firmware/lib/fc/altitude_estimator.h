// Onboard altitude and climb rate from the barometer and the accelerometer, in fixed point: a
// third-order complementary filter (the fixed-gain steady state of a Kalman filter on altitude,
// climb rate and accelerometer bias; Higgins, "A comparison of complementary and Kalman
// filtering", IEEE Trans. AES 11(3), 1975; the form ArduCopter's inertial navigation uses).
//
// Every IMU sample integrates the vertical acceleration, the accelerometer's specific force
// along gravity's direction from the attitude estimate (a dot product: no trigonometry) less
// 1 g and the bias estimate. Every pressure sample corrects altitude, climb rate and bias by
// the innovation e = baro altitude - estimate with gains 3w, 3w^2, w^3 (all three error poles
// at -w) times the time since the previous pressure sample. The accelerometer carries the
// fast motion the barometer's noise hides; the barometer holds the slow drift the
// accelerometer's bias would cause.
//
// The barometer's altitude is relative to the mean of the first 32 pressure samples (until
// then the estimate is not ready and stays 0), on the standard atmosphere's slope there (linear: 6
// mm off at 10 m). zero() makes the current estimate the origin (on arming, as MultiWii does, so
// the weather's drift before a flight does not count).
#pragma once
#include <stdint.h>

namespace fc {

class AltitudeEstimator {
 public:
  // A pressure sample (Pa / 16, BaroCompensation::pressure_x16) elapsed_ms after the last one.
  void baro(int32_t pressure_x16, uint8_t elapsed_ms);
  // An IMU sample at proto::kOnboardRateHz: the accelerometer's counts in body axes (+-8 g)
  // and gravity's direction in body axes, Q30 (AttitudeEstimator::gravity()).
  void imu(const int16_t acc[3], const int32_t gravity_q30[3]);
  void zero() { zero_ = h_; }

  bool ready() const { return ready_; }  // the reference pressure is taken
  // N-frame z (down) relative to the origin, mm, and its rate, mm/s (wire units).
  int16_t z() const;
  int16_t vz() const;
  int32_t accel_bias() const { return b_; }  // m/s^2, Q16

 private:
  int32_t p_ref_ = 0;              // Pa / 16 at the origin (while not ready: the sum so far)
  int16_t slope_ = 0;              // m per (Pa / 16) there, Q20
  int32_t h_ = 0, v_ = 0, b_ = 0;  // altitude up (m), climb rate (m/s), bias (m/s^2), Q16
  int32_t zero_ = 0;               // h_ at the origin
  uint8_t averaged_ = 0;
  bool ready_ = false;
};

}  // namespace fc
