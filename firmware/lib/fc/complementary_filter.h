// Onboard attitude estimate from the MPU-6050, used only without a HIL attitude stream
// (source onboard or mocap). Gyro integration, pulled towards the accelerometer's gravity
// direction with time constant kTau. Body axes x forward, y right, z down; float trig is fine
// here (250 Hz on the real board, never in the HIL path).
#pragma once
#include "types.h"

namespace fc {

class ComplementaryFilter {
 public:
  // gyro: body rates, rad/s. acc: specific force in body axes, in g (about (0, 0, -1) at rest).
  void update(const float gyro[3], const float acc[3], float dt);
  // roll, pitch, yaw and p, q, r in wire units; the other fields are left alone.
  void write(State& s) const;

 private:
  static constexpr float kTau = 0.5f;        // s: gyro short-term, accelerometer long-term
  static constexpr float kAccGate = 0.15f;   // trust the accelerometer only within 1 g +- 15 %
  float roll_ = 0.0f, pitch_ = 0.0f, yaw_ = 0.0f, rate_[3] = {0.0f, 0.0f, 0.0f};
  bool initialized_ = false;
};

}  // namespace fc
