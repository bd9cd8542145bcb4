// Six-degree-of-freedom rigid body driven by a load-cell wrench (paper Section II.A, Eqs. 1-11).
//
// Frames: N is North-East-Down, gravity along +n-hat z. B is fixed to the vehicle, x forward,
// y right, z down. The mass centre Bcm sits at r_Bcm/C from the load-cell point C.
//
// Generalized speeds as in the paper (Eqs. 8-9): U1..U3 are the angular velocity of B in N on
// b-hat x, y, z ("rates"); U4..U6 the N-velocity of Bcm on n-hat x, y, z ("vel"). With these
// speeds Kane's equations (Eq. 10) reduce to
//   m dU4..6/dt = F_C (on n-hat) + m g n-hat z - F_D + F_wind                   (Eqs. 1, 2)
//   I dU1..3/dt + w x I w = M_C + r_C/Bcm x F_C - M_D                           (Eqs. 3, 4)
// with F_D = diag(kx, ky, kz) U4..6 (measure numbers on n-hat, as Eq. 2 multiplies the
// derivative of the N coordinates) and M_D = diag(cx, cy, cz) U1..3 (on b-hat). The attitude
// is propagated as a unit quaternion instead of the body 1-2-3 angles of Eq. 5, which avoids
// their singularity at q_ry = +-90 deg; see attitude.hpp for the conversions.
//
// Integration: classical fixed-step RK4, `substeps` per step, the wrench held constant in B
// and the wind held constant in N over the step; the quaternion is renormalized after every
// substep.
//
// Constrained degrees of freedom (a test rig, e.g. the paper's 1-DOF pitch stand, or X and Y
// held for its Z runs): the mask order is x, y, z, roll, pitch, yaw.
//  - x, y, z: the n-hat component of Bcm's velocity (U4, U5, U6) and its derivative are held
//    at zero, so that position coordinate keeps its value exactly.
//  - roll, pitch, yaw: the body rate about b-hat x, y, z (U1, U2, U3) and its derivative are
//    held at zero; this is Kane's method with that generalized speed removed (the rig supplies
//    the constraint wrench). With a single free rotation the two other yaw-pitch-roll angles
//    keep their values exactly when the rig's axis is the body axis: roll alone always, pitch
//    alone when roll = 0, yaw alone when roll = pitch = 0 (a level start).
//  - x, y and z all held with a rotation free: the stand holds the load-cell point C (the
//    paper's single-axis stand pivots there), not Bcm. The body then turns about C: the free
//    rates obey I_C dU/dt + w x I_C w = M_C + r_Bcm/C x (m g n-hat z + F_wind - F_D) - M_D,
//    with I_C = I + m (|r|^2 E - r r^T) (parallel axes), reduced to the free rates, and Bcm
//    moves on its sphere about C: N_v_Bcm = w x r_Bcm/C. So the offset r_Bcm/C both stiffens
//    the pendulum (gravity's moment) and adds m |r|^2 to the inertia, unlike a free body.
#pragma once

#include <array>

#include "quadhil/math.hpp"
#include "quadhil/wrench.hpp"

namespace quadhil {

struct BodyParams {
  double mass = 1.20;                     // m_B [kg] (Table 1)
  Vec3 inertia{0.0112, 0.0112, 0.0205};   // principal moments about Bcm on b-hat [kg m^2]
  Vec3 r_cm_c{0.0, 0.0, -0.06};           // r_Bcm/C on b-hat [m]: Bcm 6 cm above C
  Vec3 drag_force{1.25, 1.25, 0.10};      // kx, ky, kz [N s/m] (Eq. 2)
  Vec3 drag_moment{0.165, 0.165, 0.005};  // cx, cy, cz [N m s/rad] (Eq. 4)
  double gravity = 9.80665;               // [m/s^2] along +n-hat z

  // Throws std::invalid_argument unless every value is finite, mass > 0, each principal moment
  // > 0 and they satisfy the triangle inequality, and drag coefficients >= 0.
  void validate() const;
};

// Free degrees of freedom: x, y, z, roll, pitch, yaw. true = free.
using DofMask = std::array<bool, 6>;

struct State {
  Vec3 pos;    // position of Bcm on n-hat [m]
  Vec3 vel;    // U4..U6 [m/s]
  Quat quat;   // attitude, B -> N
  Vec3 rates;  // U1..U3 [rad/s]
};

struct Acceleration {
  Vec3 linear;   // dU4..6/dt: acceleration of Bcm in N, on n-hat [m/s^2] (gravity included)
  Vec3 angular;  // dU1..3/dt: on b-hat [rad/s^2]
};

class RigidBody {
 public:
  // Throws std::invalid_argument for invalid params or substeps < 1.
  explicit RigidBody(const BodyParams& params = BodyParams{}, int substeps = 1);

  // Advances by dt > 0 with the wrench held. Throws std::invalid_argument for a non-finite
  // wrench or a non-positive or non-finite dt, std::range_error if the result is not finite;
  // the state is unchanged when it throws.
  void step(const Wrench& wrench, double dt);

  // Sets the state (quaternion normalized; a non-finite value or a zero quaternion throws
  // std::invalid_argument) and time 0. Velocities and rates of constrained DOFs are zeroed;
  // wind and the DOF mask are kept.
  void reset(const State& state);

  void set_wind(const Vec3& force_n);      // external force on Bcm, on n-hat [N]; finite
  void set_free_dof(const DofMask& mask);  // zeroes the rates of newly constrained DOFs

  const State& state() const { return state_; }
  Acceleration acceleration() const;  // at the current state, under the last step's inputs
  // At the current state under `wrench` and the current wind; std::invalid_argument if the
  // wrench is not finite.
  Acceleration acceleration(const Wrench& wrench) const;
  double time() const { return time_; }
  const BodyParams& params() const { return params_; }
  int substeps() const { return substeps_; }
  const DofMask& free_dof() const { return free_; }
  const Vec3& wind() const { return wind_; }
  const Wrench& wrench() const { return wrench_; }  // the last step's input

 private:
  // The wrench reduced to what the equations use; constant over a step.
  struct Inputs {
    Vec3 force_b;    // F_C on b-hat
    Vec3 moment_cm;  // M_C + r_C/Bcm x F_C: moment about Bcm on b-hat
    Vec3 moment_c;   // M_C: moment about C on b-hat (the stand's pivot)
    Vec3 external;   // m g n-hat z + F_wind on n-hat
  };
  struct Derivative {
    Vec3 pos_dot;
    Vec3 vel_dot;
    Quat quat_dot;
    Vec3 rates_dot;
  };

  Inputs inputs(const Wrench& wrench) const;
  Derivative derivative(const State& s, const Inputs& in) const;
  State rk4(const State& s, const Inputs& in, double h) const;
  void constrain(State& s) const;
  Vec3 pivot_rates_dot(const State& s, const Inputs& in) const;
  void place_on_pivot(State& s) const;  // Bcm's position and velocity from C and the attitude

  BodyParams params_;
  int substeps_;
  Vec3 r_c_cm_;                     // r_C/Bcm = -r_Bcm/C
  Vec3 trans_free_{1.0, 1.0, 1.0};  // 1 free, 0 constrained, per n-hat axis
  Vec3 rot_free_{1.0, 1.0, 1.0};    // 1 free, 0 constrained, per b-hat axis
  DofMask free_{true, true, true, true, true, true};
  bool pivot_ = false;  // x, y, z held and a rotation free: the body turns about C
  Vec3 pivot_point_;    // C on n-hat while pivot_
  State state_;
  Vec3 wind_;
  Wrench wrench_;
  double time_ = 0.0;
};

}  // namespace quadhil
