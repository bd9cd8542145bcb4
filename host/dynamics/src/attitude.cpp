#include "quadhil/attitude.hpp"

#include <cmath>

namespace quadhil {
namespace {

Quat about_x(double a) { return {std::cos(0.5 * a), std::sin(0.5 * a), 0.0, 0.0}; }
Quat about_y(double a) { return {std::cos(0.5 * a), 0.0, std::sin(0.5 * a), 0.0}; }
Quat about_z(double a) { return {std::cos(0.5 * a), 0.0, 0.0, std::sin(0.5 * a)}; }

// |cos| of the middle angle below which the sequence is taken as gimbal-locked: the first and
// third angles are then not separable, the third is set to 0 and the first carries the rotation.
constexpr double kGimbalLock = 1e-9;

}  // namespace

Mat3 dcm_from_quat(const Quat& q) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  return {{{1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)},
           {2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)},
           {2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)}}};
}

Quat quat_from_ypr(const Ypr& a) { return about_z(a.yaw) * about_y(a.pitch) * about_x(a.roll); }

// From R = Rz(yaw) Ry(pitch) Rx(roll): R20 = -s_pitch, R21 = c_pitch s_roll, R22 = c_pitch c_roll,
// R10 = s_yaw c_pitch, R00 = c_yaw c_pitch. atan2 for pitch stays accurate near +-90 deg.
// Locked (pitch = +-90 deg, roll = 0): R01 = -s_yaw, R11 = c_yaw.
Ypr ypr_from_quat(const Quat& q) {
  const Mat3 r = dcm_from_quat(q);
  const double c_pitch = std::hypot(r.m[2][1], r.m[2][2]);
  const double pitch = std::atan2(-r.m[2][0], c_pitch);
  if (c_pitch < kGimbalLock) return {std::atan2(-r.m[0][1], r.m[1][1]), pitch, 0.0};
  return {std::atan2(r.m[1][0], r.m[0][0]), pitch, std::atan2(r.m[2][1], r.m[2][2])};
}

Quat quat_from_body123(const Body123& a) { return about_x(a.q1) * about_y(a.q2) * about_z(a.q3); }

// From R = Rx(q1) Ry(q2) Rz(q3) = (Eq. 11)^T: R02 = s2, R12 = -s1 c2, R22 = c1 c2,
// R01 = -s3 c2, R00 = c2 c3. Locked (q2 = +-90 deg, q3 = 0): R10 = +-s1, R11 = c1.
Body123 body123_from_quat(const Quat& q) {
  const Mat3 r = dcm_from_quat(q);
  const double c2 = std::hypot(r.m[1][2], r.m[2][2]);
  const double q2 = std::atan2(r.m[0][2], c2);
  if (c2 < kGimbalLock) return {std::atan2(q2 > 0.0 ? r.m[1][0] : -r.m[1][0], r.m[1][1]), q2, 0.0};
  return {std::atan2(-r.m[1][2], r.m[2][2]), q2, std::atan2(-r.m[0][1], r.m[0][0])};
}

}  // namespace quadhil
