// The board's own sensors fed from the plant on the native loop: the MPU-6050's reading and the
// MS5611's pressure, operation for operation as quadhil/vehicle/sensors.py computes them
// (ImuModel.measure, BaroModel.measure), so the native and the general path hand the emulated
// chips the same doubles (tests/closed_loop/test_native_loop.py compares their logs). The
// models' constants and the noise come from Python: the draws are numpy's, made per segment.
#pragma once

#include <array>

#include "quadhil/attitude.hpp"
#include "quadhil/math.hpp"

namespace quadhil {

struct ImuModelParams {
  Mat3 mount{};                       // sensor = mount body (R_MOUNT)
  std::array<double, 3> gravity_n{};  // G_N [m/s^2]
  std::array<double, 3> bias_gyro{}, bias_acc{};
  double noise_gyro = 0.0, noise_acc = 0.0;  // standard deviations per axis and sample
  double temp_c = 25.0;
  // Standard normal draws per sample: 3 for the gyro if it is noisy, then 3 for the
  // accelerometer if it is.
  int draws() const { return (noise_gyro != 0.0 ? 3 : 0) + (noise_acc != 0.0 ? 3 : 0); }
};

struct ImuReading {
  std::array<double, 3> gyro{}, acc{};  // sensor axes: rad/s, m/s^2
};

// quat B->N (normalised here, as quat_to_dcm does), body rates, the mass centre's N-frame
// acceleration; noise: draws() standard normal values.
ImuReading imu_reading(const ImuModelParams& p, const Quat& quat, const Vec3& rates,
                       const Vec3& acc_n, const double* noise);

struct BaroModelParams {
  double p0_pa = 0.0, t0_k = 0.0, lapse_k_per_m = 0.0, exponent = 0.0;  // the ISA troposphere
  double field_elevation_m = 0.0, noise_pa = 0.0, temp_c = 25.0;
  int draws() const { return noise_pa != 0.0 ? 1 : 0; }
};

// Pressure [Pa] at N-frame z [m] (down) above the field; noise: draws() standard normal values.
double baro_pressure(const BaroModelParams& p, double z_m, const double* noise);

}  // namespace quadhil
