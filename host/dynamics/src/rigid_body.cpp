#include "quadhil/rigid_body.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace quadhil {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

bool is_finite(const State& s) {
  return is_finite(s.pos) && is_finite(s.vel) && is_finite(s.quat) && is_finite(s.rates);
}

Vec3 free_factors(bool a, bool b, bool c) { return {a ? 1.0 : 0.0, b ? 1.0 : 0.0, c ? 1.0 : 0.0}; }

double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// v_B = R(q)^T v_N.
Vec3 unrotate(const Quat& q, const Vec3& v) { return rotate(Quat{q.w, -q.x, -q.y, -q.z}, v); }

// Symmetric 3x3 matrix as its columns.
struct Sym3 {
  Vec3 c0, c1, c2;
  Vec3 operator*(const Vec3& v) const { return v.x * c0 + v.y * c1 + v.z * c2; }
};

// Solves A x = b (A non-singular) by Cramer's rule.
Vec3 solve(const Sym3& a, const Vec3& b) {
  const double det = dot(a.c0, cross(a.c1, a.c2));
  return {dot(b, cross(a.c1, a.c2)) / det, dot(a.c0, cross(b, a.c2)) / det,
          dot(a.c0, cross(a.c1, b)) / det};
}

}  // namespace

void BodyParams::validate() const {
  require(std::isfinite(mass) && mass > 0.0, "mass must be finite and > 0");
  require(is_finite(inertia) && inertia.x > 0.0 && inertia.y > 0.0 && inertia.z > 0.0,
          "inertia: principal moments must be finite and > 0");
  require(inertia.x + inertia.y >= inertia.z && inertia.y + inertia.z >= inertia.x &&
              inertia.z + inertia.x >= inertia.y,
          "inertia: principal moments must satisfy the triangle inequality");
  require(is_finite(r_cm_c), "r_cm_c must be finite");
  require(
      is_finite(drag_force) && drag_force.x >= 0.0 && drag_force.y >= 0.0 && drag_force.z >= 0.0,
      "drag_force coefficients must be finite and >= 0");
  require(is_finite(drag_moment) && drag_moment.x >= 0.0 && drag_moment.y >= 0.0 &&
              drag_moment.z >= 0.0,
          "drag_moment coefficients must be finite and >= 0");
  require(std::isfinite(gravity), "gravity must be finite");
}

RigidBody::RigidBody(const BodyParams& params, int substeps)
    : params_(params), substeps_(substeps), r_c_cm_(-params.r_cm_c) {
  params_.validate();
  require(substeps >= 1, "substeps must be >= 1");
}

RigidBody::Inputs RigidBody::inputs(const Wrench& wrench) const {
  return {wrench.force, wrench.moment + cross(r_c_cm_, wrench.force), wrench.moment,
          Vec3{0.0, 0.0, params_.mass * params_.gravity} + wind_};
}

RigidBody::Derivative RigidBody::derivative(const State& s, const Inputs& in) const {
  const BodyParams& p = params_;
  // Eqs. 1-2: m N_a_Bcm = F_C + m g n_z - diag(k) N_v_Bcm (+ wind), on n-hat.
  const Vec3 force_n = rotate(s.quat, in.force_b) + in.external - hadamard(p.drag_force, s.vel);
  // Eqs. 3-4 about Bcm: I w_dot = M_Bcm - diag(c) w - w x (I w), on b-hat.
  const Vec3 moment = in.moment_cm - hadamard(p.drag_moment, s.rates) -
                      cross(s.rates, hadamard(p.inertia, s.rates));
  // Quaternion kinematics, q_dot = 1/2 q (x) (0, w), in place of Eq. 5.
  const Quat quat_dot = 0.5 * (s.quat * Quat{0.0, s.rates.x, s.rates.y, s.rates.z});
  if (pivot_) {
    const Vec3 r = p.r_cm_c;
    const Vec3 w_dot = pivot_rates_dot(s, in);
    return {rotate(s.quat, cross(s.rates, r)),
            rotate(s.quat, cross(w_dot, r) + cross(s.rates, cross(s.rates, r))), quat_dot, w_dot};
  }
  return {s.vel, hadamard(trans_free_, force_n / p.mass), quat_dot,
          hadamard(rot_free_, divide(moment, p.inertia))};
}

Vec3 RigidBody::pivot_rates_dot(const State& s, const Inputs& in) const {
  const BodyParams& p = params_;
  const Vec3 r = p.r_cm_c;
  const Vec3& w = s.rates;
  const Vec3 vel_n = rotate(s.quat, cross(w, r));
  // Gravity, wind and drag act at Bcm; the load cell's force passes through C.
  const Vec3 at_cm = unrotate(s.quat, in.external - hadamard(p.drag_force, vel_n));
  const double rr = dot(r, r);
  const Sym3 inertia_c{Vec3{p.inertia.x, 0.0, 0.0} + p.mass * (rr * Vec3{1.0, 0.0, 0.0} - r.x * r),
                       Vec3{0.0, p.inertia.y, 0.0} + p.mass * (rr * Vec3{0.0, 1.0, 0.0} - r.y * r),
                       Vec3{0.0, 0.0, p.inertia.z} + p.mass * (rr * Vec3{0.0, 0.0, 1.0} - r.z * r)};
  const Vec3 moment =
      in.moment_c + cross(r, at_cm) - hadamard(p.drag_moment, w) - cross(w, inertia_c * w);
  // Held rates stay zero: their rows and columns become the identity, their moments zero.
  const auto keep = [this](double free, const Vec3& col, const Vec3& unit) {
    return free == 1.0 ? hadamard(rot_free_, col) : unit;
  };
  const Sym3 reduced{keep(rot_free_.x, inertia_c.c0, {1.0, 0.0, 0.0}),
                     keep(rot_free_.y, inertia_c.c1, {0.0, 1.0, 0.0}),
                     keep(rot_free_.z, inertia_c.c2, {0.0, 0.0, 1.0})};
  return hadamard(rot_free_, solve(reduced, hadamard(rot_free_, moment)));
}

void RigidBody::place_on_pivot(State& s) const {
  s.pos = pivot_point_ + rotate(s.quat, params_.r_cm_c);
  s.vel = rotate(s.quat, cross(s.rates, params_.r_cm_c));
}

State RigidBody::rk4(const State& s, const Inputs& in, double h) const {
  const auto at = [&s](const Derivative& d, double a) {
    return State{s.pos + a * d.pos_dot, s.vel + a * d.vel_dot, s.quat + a * d.quat_dot,
                 s.rates + a * d.rates_dot};
  };
  const Derivative k1 = derivative(s, in);
  const Derivative k2 = derivative(at(k1, 0.5 * h), in);
  const Derivative k3 = derivative(at(k2, 0.5 * h), in);
  const Derivative k4 = derivative(at(k3, h), in);
  const double c = h / 6.0;
  State out{s.pos + c * (k1.pos_dot + 2.0 * (k2.pos_dot + k3.pos_dot) + k4.pos_dot),
            s.vel + c * (k1.vel_dot + 2.0 * (k2.vel_dot + k3.vel_dot) + k4.vel_dot),
            s.quat + c * (k1.quat_dot + 2.0 * (k2.quat_dot + k3.quat_dot) + k4.quat_dot),
            s.rates + c * (k1.rates_dot + 2.0 * (k2.rates_dot + k3.rates_dot) + k4.rates_dot)};
  out.quat = normalized(out.quat);
  if (pivot_) place_on_pivot(out);
  return out;
}

void RigidBody::step(const Wrench& wrench, double dt) {
  require(std::isfinite(dt) && dt > 0.0, "dt must be finite and > 0");
  require(is_finite(wrench), "wrench must be finite");
  const Inputs in = inputs(wrench);
  const double h = dt / substeps_;
  State s = state_;
  for (int i = 0; i < substeps_; ++i) s = rk4(s, in, h);
  if (!is_finite(s)) throw std::range_error("integration produced a non-finite state");
  state_ = s;
  wrench_ = wrench;
  time_ += dt;
}

void RigidBody::constrain(State& s) const {
  s.vel = hadamard(trans_free_, s.vel);
  s.rates = hadamard(rot_free_, s.rates);
  if (pivot_) place_on_pivot(s);
}

void RigidBody::reset(const State& state) {
  require(is_finite(state), "state must be finite");
  require(norm(state.quat) > 0.0, "quaternion must be non-zero");
  State s = state;
  s.quat = normalized(s.quat);
  pivot_point_ = s.pos - rotate(s.quat, params_.r_cm_c);
  constrain(s);
  state_ = s;
  wrench_ = Wrench{};
  time_ = 0.0;
}

void RigidBody::set_wind(const Vec3& force_n) {
  require(is_finite(force_n), "wind force must be finite");
  wind_ = force_n;
}

void RigidBody::set_free_dof(const DofMask& mask) {
  free_ = mask;
  trans_free_ = free_factors(mask[0], mask[1], mask[2]);
  rot_free_ = free_factors(mask[3], mask[4], mask[5]);
  pivot_ = !mask[0] && !mask[1] && !mask[2] && (mask[3] || mask[4] || mask[5]);
  pivot_point_ = state_.pos - rotate(state_.quat, params_.r_cm_c);
  constrain(state_);
}

Acceleration RigidBody::acceleration(const Wrench& wrench) const {
  require(is_finite(wrench), "wrench must be finite");
  const Derivative d = derivative(state_, inputs(wrench));
  return {d.vel_dot, d.rates_dot};
}

Acceleration RigidBody::acceleration() const { return acceleration(wrench_); }

}  // namespace quadhil
