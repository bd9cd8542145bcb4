// Python module quadhil._dynamics. Vectors cross the boundary as numpy float64 arrays (lists
// and tuples are accepted too); C++ std::invalid_argument and std::range_error become
// ValueError.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>

#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "quadhil/attitude.hpp"
#include "quadhil/plant.hpp"
#include "quadhil/rigid_body.hpp"
#include "attitude_bindings.hpp"
#include "kernel_bindings.hpp"
#include "numpy_cast.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace quadhil;

// numpy <-> fixed-size C++ values: numpy_cast.hpp
using quadhil::numpy_cast::Array;
using quadhil::numpy_cast::Flat;
using quadhil::numpy_cast::new_array;
using quadhil::numpy_cast::rows_of;

namespace {

// PlantParams.rotors as a Python sequence whose items are the C++ structs themselves.
struct RotorList {
  PlantParams* params;
  RotorParams& at(Py_ssize_t i) {
    if (i < 0) i += 4;
    if (i < 0 || i >= 4) throw nb::index_error("motor index out of range 0..3");
    return params->rotors[static_cast<size_t>(i)];
  }
};

constexpr std::array<const char*, 6> kDofNames{"x", "y", "z", "roll", "pitch", "yaw"};

Vec3 ypr_vector(const Quat& q) {
  const Ypr a = ypr_from_quat(q);
  return {a.yaw, a.pitch, a.roll};
}

nb::dict state_dict(const RigidBody& body) {
  const State& s = body.state();
  const Acceleration a = body.acceleration();
  nb::dict d;
  d["t"] = body.time();
  d["pos"] = s.pos;
  d["vel"] = s.vel;
  d["quat"] = s.quat;
  d["ypr"] = ypr_vector(s.quat);
  d["rates"] = s.rates;
  d["acc"] = a.linear;
  d["ang_acc"] = a.angular;
  return d;
}

State make_state(const std::optional<Vec3>& pos, const std::optional<Vec3>& vel,
                 const std::optional<Quat>& quat, const std::optional<Vec3>& ypr,
                 const std::optional<Vec3>& rates) {
  if (quat && ypr) throw std::invalid_argument("give quat or ypr, not both");
  State s;
  s.pos = pos.value_or(Vec3{});
  s.vel = vel.value_or(Vec3{});
  if (quat) s.quat = *quat;
  if (ypr) s.quat = quat_from_ypr({ypr->x, ypr->y, ypr->z});
  s.rates = rates.value_or(Vec3{});
  return s;
}

DofMask dof_mask(nb::handle mask) {
  nb::object seq = nb::steal(PySequence_Fast(mask.ptr(), "free_dof must be a sequence of 6 bools"));
  if (!seq.is_valid()) throw nb::python_error();
  if (PySequence_Fast_GET_SIZE(seq.ptr()) != 6)
    throw std::invalid_argument("free_dof needs 6 flags: x, y, z, roll, pitch, yaw");
  DofMask m;
  for (size_t i = 0; i < 6; ++i) {
    const int truth = PyObject_IsTrue(PySequence_Fast_GET_ITEM(seq.ptr(), i));
    if (truth < 0) throw nb::python_error();
    m[i] = truth != 0;
  }
  return m;
}

// RigidBody.simulate: steps a copy, so a failure leaves the body untouched.
nb::dict simulate(RigidBody& body, nb::handle wrenches, double dt) {
  const auto w = rows_of(wrenches, 6, "wrenches");
  if (w.ndim() != 2) throw std::invalid_argument("wrenches must have shape (N, 6)");
  const size_t n = w.shape(0);
  std::vector<double> t(n), pos(3 * n), vel(3 * n), quat(4 * n), ypr(3 * n), rates(3 * n),
      acc(3 * n), ang_acc(3 * n);
  RigidBody b = body;
  for (size_t i = 0; i < n; ++i) {
    b.step(Flat<Wrench>::get(w.data() + 6 * i), dt);
    const State& s = b.state();
    const Acceleration a = b.acceleration();
    t[i] = b.time();
    Flat<Vec3>::put(s.pos, &pos[3 * i]);
    Flat<Vec3>::put(s.vel, &vel[3 * i]);
    Flat<Quat>::put(s.quat, &quat[4 * i]);
    Flat<Vec3>::put(ypr_vector(s.quat), &ypr[3 * i]);
    Flat<Vec3>::put(s.rates, &rates[3 * i]);
    Flat<Vec3>::put(a.linear, &acc[3 * i]);
    Flat<Vec3>::put(a.angular, &ang_acc[3 * i]);
  }
  body = b;
  nb::dict d;
  d["t"] = new_array(t.data(), {n});
  d["pos"] = new_array(pos.data(), {n, 3});
  d["vel"] = new_array(vel.data(), {n, 3});
  d["quat"] = new_array(quat.data(), {n, 4});
  d["ypr"] = new_array(ypr.data(), {n, 3});
  d["rates"] = new_array(rates.data(), {n, 3});
  d["acc"] = new_array(acc.data(), {n, 3});
  d["ang_acc"] = new_array(ang_acc.data(), {n, 3});
  return d;
}

constexpr const char* kStateDoc =
    "Snapshot dict: t [s]; pos, vel (N frame, mass centre) [m, m/s]; quat (w, x, y, z), B->N; "
    "ypr (yaw, pitch, roll) 3-2-1 [rad]; rates (body p, q, r) [rad/s]; acc = d vel/dt (N frame; "
    "free fall reads +g on z) [m/s^2] and ang_acc = d rates/dt [rad/s^2], at this state under "
    "the last step's inputs.";

constexpr const char* kResetArgs =
    "pos, vel: N frame [m, m/s]; quat (w, x, y, z) B->N or ypr (yaw, pitch, roll) [rad], not "
    "both; rates: body [rad/s]. Omitted values are zero (level attitude). Time restarts at 0; "
    "wind and free_dof are kept, constrained rates zeroed.";

constexpr const char* kPlantResetArgs =
    "As RigidBody.reset, plus rotor_speed of motors 1..4 [rad/s] (default stopped). The sensor "
    "is reseeded and starts at the true wrench plus bias.";

}  // namespace

NB_MODULE(_dynamics, m) {
  m.doc() =
      "quadhil 6-DOF dynamics core: rigid body on a load cell (Fields, Ellis and King, "
      "Eqs. 1-11), rotor and load-cell models, attitude conversions.";
  m.attr("DOF_NAMES") = nb::make_tuple(kDofNames[0], kDofNames[1], kDofNames[2], kDofNames[3],
                                       kDofNames[4], kDofNames[5]);

  // ---- parameters ----
  const BodyParams bd;
  nb::class_<BodyParams>(m, "BodyParams",
                         "Rigid-body parameters (paper Table 1 and best-fit drag). Vector "
                         "fields are copied in and out: assign whole arrays.")
      .def(nb::init<double, Vec3, Vec3, Vec3, Vec3, double>(), "mass"_a = bd.mass,
           "inertia"_a = bd.inertia, "r_cm_c"_a = bd.r_cm_c, "drag_force"_a = bd.drag_force,
           "drag_moment"_a = bd.drag_moment, "gravity"_a = bd.gravity)
      .def_rw("mass", &BodyParams::mass, "m_B [kg]")
      .def_rw("inertia", &BodyParams::inertia,
              "principal moments about Bcm on b-hat x, y, z [kg m^2]")
      .def_rw("r_cm_c", &BodyParams::r_cm_c, "r_Bcm/C: mass centre relative to C, on b-hat [m]")
      .def_rw("drag_force", &BodyParams::drag_force, "kx, ky, kz on n-hat [N s/m] (Eq. 2)")
      .def_rw("drag_moment", &BodyParams::drag_moment, "cx, cy, cz on b-hat [N m s/rad] (Eq. 4)")
      .def_rw("gravity", &BodyParams::gravity, "[m/s^2] along +n-hat z")
      .def("validate", &BodyParams::validate, "Raise ValueError if a value is not physical.");

  const RotorParams rd;
  nb::class_<RotorParams>(m, "RotorParams",
                          "One ESC+motor+propeller: pulse width -> speed (first-order lag) -> "
                          "thrust kt w^2, reaction torque torque_ratio * thrust.")
      .def(nb::init<double, double, double, double, double, double>(),
           "pwm_min_us"_a = rd.pwm_min_us, "pwm_max_us"_a = rd.pwm_max_us,
           "omega_max"_a = rd.omega_max, "kt"_a = rd.kt, "torque_ratio"_a = rd.torque_ratio,
           "tau"_a = rd.tau)
      .def_rw("pwm_min_us", &RotorParams::pwm_min_us, "no thrust at or below [us]")
      .def_rw("pwm_max_us", &RotorParams::pwm_max_us, "full command [us]")
      .def_rw("omega_max", &RotorParams::omega_max, "speed at full command [rad/s]")
      .def_rw("kt", &RotorParams::kt, "thrust coefficient [N s^2/rad^2]")
      .def_rw("torque_ratio", &RotorParams::torque_ratio, "reaction torque / thrust [m]")
      .def_rw("tau", &RotorParams::tau, "speed time constant [s]")
      .def_prop_ro(
          "max_thrust", [](const RotorParams& p) { return p.kt * p.omega_max * p.omega_max; },
          "thrust at full command [N]")
      .def("validate", &RotorParams::validate, "Raise ValueError if a value is not physical.");

  const SensorParams sd;
  nb::class_<SensorParams>(m, "SensorParams",
                           "Load-cell acquisition: sample rate, per-channel bias and white "
                           "noise (Fx, Fy, Fz, Mx, My, Mz), then a first-order low-pass.")
      .def(nb::init<double, double, Wrench, Wrench, std::uint64_t>(), "rate_hz"_a = sd.rate_hz,
           "lowpass_hz"_a = sd.lowpass_hz, "noise_std"_a = sd.noise_std, "bias"_a = sd.bias,
           "seed"_a = sd.seed)
      .def_rw("rate_hz", &SensorParams::rate_hz, "sample rate [Hz]")
      .def_rw("lowpass_hz", &SensorParams::lowpass_hz, "first-order cut-off [Hz]; inf = none")
      .def_rw("noise_std", &SensorParams::noise_std, "per channel, before the filter [N, N m]")
      .def_rw("bias", &SensorParams::bias, "per channel [N, N m]")
      .def_rw("seed", &SensorParams::seed, "noise seed; the same seed repeats the same noise")
      .def("validate", &SensorParams::validate, "Raise ValueError if a value is not physical.");

  nb::class_<RotorList>(m, "RotorList", "The four RotorParams of a PlantParams, by reference.")
      .def("__len__", [](const RotorList&) { return 4; })
      .def(
          "__getitem__", [](RotorList& l, Py_ssize_t i) -> RotorParams& { return l.at(i); },
          nb::rv_policy::reference_internal)
      .def("__setitem__", [](RotorList& l, Py_ssize_t i, const RotorParams& r) { l.at(i) = r; });

  nb::class_<PlantParams>(m, "PlantParams", "Everything the emulated vehicle needs.")
      .def(nb::init<>())
      .def_rw("body", &PlantParams::body)
      .def_rw("substeps", &PlantParams::substeps, "RK4 substeps per step")
      .def_prop_rw(
          "arm_length", [](const PlantParams& p) { return p.airframe.arm_length; },
          [](PlantParams& p, double v) { p.airframe.arm_length = v; }, "[m], centre to rotor axis")
      .def_prop_rw(
          "rotors", [](PlantParams& p) { return RotorList{&p}; },
          [](PlantParams& p, nb::sequence rotors) {
            if (nb::len(rotors) != 4)
              throw std::invalid_argument("rotors needs 4 RotorParams (motors 1..4)");
            for (size_t i = 0; i < 4; ++i) p.rotors[i] = nb::cast<RotorParams>(rotors[i]);
          },
          nb::for_getter(nb::keep_alive<0, 1>()),
          "RotorParams of motors 1..4 (index 0..3); items edit and assign in place")
      .def_rw("sensor", &PlantParams::sensor);

  // ---- rigid body ----
  nb::class_<RigidBody>(m, "RigidBody",
                        "6-DOF rigid body driven by the load-cell wrench (F_C, M_C): force and "
                        "moment about C that the rotors exert on the vehicle, in body axes.")
      .def(nb::init<const BodyParams&, int>(), "params"_a = BodyParams{}, "substeps"_a = 1)
      .def("step", &RigidBody::step, "wrench"_a, "dt"_a,
           "Advance dt [s] with wrench (Fx, Fy, Fz, Mx, My, Mz) [N, N m] held.")
      .def("simulate", &simulate, "wrenches"_a, "dt"_a,
           "Step once per row of wrenches (N, 6); returns the state dict with one row per step.")
      .def(
          "reset",
          [](RigidBody& b, std::optional<Vec3> pos, std::optional<Vec3> vel,
             std::optional<Quat> quat, std::optional<Vec3> ypr,
             std::optional<Vec3> rates) { b.reset(make_state(pos, vel, quat, ypr, rates)); },
          "pos"_a = nb::none(), "vel"_a = nb::none(), "quat"_a = nb::none(), "ypr"_a = nb::none(),
          "rates"_a = nb::none(), kResetArgs)
      .def(
          "acceleration",
          [](const RigidBody& b, const Wrench& w) {
            const Acceleration a = b.acceleration(w);
            return nb::make_tuple(a.linear, a.angular);
          },
          "wrench"_a,
          "(acc, ang_acc) at the current state under wrench and the current wind: dU4..6/dt "
          "on n-hat [m/s^2], dU1..3/dt on b-hat [rad/s^2]. The state does not change.")
      .def("set_wind", &RigidBody::set_wind, "force"_a,
           "External force on the mass centre, N frame [N].")
      .def_prop_ro("wind", &RigidBody::wind)
      .def_prop_rw(
          "free_dof",
          [](const RigidBody& b) {
            const DofMask& f = b.free_dof();
            return nb::make_tuple(f[0], f[1], f[2], f[3], f[4], f[5]);
          },
          [](RigidBody& b, nb::handle mask) { b.set_free_dof(dof_mask(mask)); },
          "Free flags for x, y, z (mass centre, N frame) and roll, pitch, yaw (body rates p, q, "
          "r). A constrained translation keeps its coordinate; a constrained rotation holds its "
          "body rate at zero.")
      .def_prop_ro("state", &state_dict, kStateDoc)
      .def_prop_ro("time", &RigidBody::time)
      .def_prop_ro("wrench", &RigidBody::wrench, "the last step's input")
      .def_prop_ro("params", &RigidBody::params, nb::rv_policy::copy)
      .def_prop_ro("substeps", &RigidBody::substeps);

  // ---- plant ----
  nb::class_<Plant>(m, "Plant",
                    "Emulated vehicle: rotors from ESC pulse widths, virtual load cell, rigid "
                    "body integrated from the measured wrench. One call per step.")
      .def(nb::init<const PlantParams&>(), "params"_a = PlantParams{})
      .def("step", &Plant::step, "motor_us"_a, "dt"_a,
           "Advance dt [s] with the pulse widths of motors 1..4 [us] held.")
      .def(
          "reset",
          [](Plant& p, std::optional<Vec3> pos, std::optional<Vec3> vel, std::optional<Quat> quat,
             std::optional<Vec3> ypr, std::optional<Vec3> rates,
             std::optional<std::array<double, 4>> rotor_speed) {
            p.reset(make_state(pos, vel, quat, ypr, rates),
                    rotor_speed.value_or(std::array<double, 4>{}));
          },
          "pos"_a = nb::none(), "vel"_a = nb::none(), "quat"_a = nb::none(), "ypr"_a = nb::none(),
          "rates"_a = nb::none(), "rotor_speed"_a = nb::none(), kPlantResetArgs)
      .def(
          "set_wind", [](Plant& p, const Vec3& f) { p.body().set_wind(f); }, "force"_a,
          "External force on the mass centre, N frame [N].")
      .def_prop_ro("body", nb::overload_cast<>(&Plant::body), nb::rv_policy::reference_internal,
                   "the RigidBody (free_dof, wind, ...)")
      .def_prop_ro(
          "state", [](const Plant& p) { return state_dict(p.body()); }, kStateDoc)
      .def_prop_ro("wrench_measured", &Plant::wrench_measured,
                   "latest load-cell sample (Fx, Fy, Fz, Mx, My, Mz) [N, N m]; drives the body")
      .def_prop_ro("wrench_true", &Plant::wrench_true, "the rotors' wrench now, noise-free")
      .def_prop_ro("rotor_speed", &Plant::rotor_speed, "motors 1..4 [rad/s]")
      .def_prop_ro("time", &Plant::time)
      .def_prop_ro("params", &Plant::params, nb::rv_policy::copy);

  bind_attitude(m);
  bind_kernel(m);
}
