#include "quadhil/onboard_sensors.hpp"

#include <cmath>

namespace quadhil {
namespace {

// numpy's m @ v for a 3x3 and a 3-vector: each row's products summed left to right.
std::array<double, 3> mat_vec(const Mat3& m, const std::array<double, 3>& v) {
  std::array<double, 3> out{};
  for (int i = 0; i < 3; ++i) out[i] = m.m[i][0] * v[0] + m.m[i][1] * v[1] + m.m[i][2] * v[2];
  return out;
}

}  // namespace

ImuReading imu_reading(const ImuModelParams& p, const Quat& quat, const Vec3& rates,
                       const Vec3& acc_n, const double* noise) {
  const Mat3 r_nb = dcm_from_quat(normalized(quat));
  const std::array<double, 3> d = {acc_n.x - p.gravity_n[0], acc_n.y - p.gravity_n[1],
                                   acc_n.z - p.gravity_n[2]};
  std::array<double, 3> f_b{};  // r_nb.T @ d
  for (int j = 0; j < 3; ++j)
    f_b[j] = r_nb.m[0][j] * d[0] + r_nb.m[1][j] * d[1] + r_nb.m[2][j] * d[2];
  ImuReading out;
  out.gyro = mat_vec(p.mount, {rates.x, rates.y, rates.z});
  out.acc = mat_vec(p.mount, f_b);
  for (int i = 0; i < 3; ++i) {
    out.gyro[i] += p.bias_gyro[i];
    out.acc[i] += p.bias_acc[i];
  }
  if (p.noise_gyro != 0.0) {
    for (int i = 0; i < 3; ++i) out.gyro[i] += p.noise_gyro * noise[i];
    noise += 3;
  }
  if (p.noise_acc != 0.0) {
    for (int i = 0; i < 3; ++i) out.acc[i] += p.noise_acc * noise[i];
  }
  return out;
}

double baro_pressure(const BaroModelParams& p, double z_m, const double* noise) {
  const double altitude_m = p.field_elevation_m - z_m;
  double pa = p.p0_pa * std::pow(1.0 - p.lapse_k_per_m * altitude_m / p.t0_k, p.exponent);
  if (p.noise_pa != 0.0) pa += p.noise_pa * noise[0];
  return pa;
}

}  // namespace quadhil
