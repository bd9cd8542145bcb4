// Attitude representations and conversions.
//
// The attitude quaternion q maps body (B) components to Newtonian (N, North-East-Down) ones:
// v_N = R(q) v_B, R(q) = N_R_B = (B_R_N)^T, with B_R_N the matrix of the paper's Eq. 11.
//
// Angle triples:
//  - Ypr: aerospace yaw-pitch-roll, a 3-2-1 sequence: R = Rz(yaw) Ry(pitch) Rx(roll).
//    Stored in that order, (yaw, pitch, roll), in radians. This is what MSP reports.
//  - Body123: the paper's body-fixed 1-2-3 angles (q_rx, q_ry, q_rz) of Eqs. 5 and 11:
//    R = Rx(q_rx) Ry(q_ry) Rz(q_rz).
// Rx, Ry, Rz are active right-handed rotations about the named axis.
#pragma once

#include "quadhil/math.hpp"

namespace quadhil {

struct Mat3 {
  double m[3][3];
};

struct Ypr {
  double yaw = 0.0, pitch = 0.0, roll = 0.0;
};

struct Body123 {
  double q1 = 0.0, q2 = 0.0, q3 = 0.0;
};

Mat3 dcm_from_quat(const Quat& q);  // N_R_B

Quat quat_from_ypr(const Ypr& a);
Ypr ypr_from_quat(const Quat& q);  // pitch in [-pi/2, pi/2], yaw and roll in (-pi, pi]

Quat quat_from_body123(const Body123& a);
Body123 body123_from_quat(const Quat& q);  // q2 in [-pi/2, pi/2], q1 and q3 in (-pi, pi]

}  // namespace quadhil
