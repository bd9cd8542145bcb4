// The emulated vehicle on its virtual load cell: four rotors driven by ESC pulse widths, the
// sensor model reading their wrench (the tared reading of a clamped vehicle: rotor wrench
// only, no gravity), and the rigid body integrated from the measured wrench, as the real HIL
// integrates the real load cell's.
//
// One step of dt with the pulse widths held: the rotors advance exactly; at each sample
// instant of the load cell inside the step the sensor samples the rotors' wrench; then the
// body is integrated over dt with the latest measured wrench held (docs/design.md, "One
// step": read the motor outputs, compute the load-cell wrench, integrate one step).
#pragma once

#include <array>

#include "quadhil/airframe.hpp"
#include "quadhil/load_cell.hpp"
#include "quadhil/rigid_body.hpp"
#include "quadhil/rotor.hpp"

namespace quadhil {

struct PlantParams {
  BodyParams body;
  int substeps = 1;  // RK4 substeps per step
  Airframe airframe;
  std::array<RotorParams, 4> rotors;  // motors 1..4
  SensorParams sensor;
};

class Plant {
 public:
  // Throws std::invalid_argument for invalid params. Starts at rest, rotors stopped.
  explicit Plant(const PlantParams& params = PlantParams{});

  // Throws std::invalid_argument for a non-finite pulse width or a non-positive or
  // non-finite dt, std::range_error if the body diverges; the plant is unchanged when it throws.
  void step(const std::array<double, 4>& pulse_us, double dt);

  // Body state (see RigidBody::reset) and rotor speeds [rad/s] (finite, >= 0); time 0, the
  // sensor reseeded and its output at the true wrench plus bias.
  void reset(const State& state, const std::array<double, 4>& rotor_speed);

  RigidBody& body() { return body_; }
  const RigidBody& body() const { return body_; }
  Wrench wrench_true() const { return params_.airframe.wrench(rotors_); }
  const Wrench& wrench_measured() const { return sensor_.measured(); }
  std::array<double, 4> rotor_speed() const;
  double time() const { return body_.time(); }
  const PlantParams& params() const { return params_; }

 private:
  PlantParams params_;
  RigidBody body_;
  std::array<Rotor, 4> rotors_;
  LoadCellSensor sensor_;
  double since_sample_ = 0.0;  // time since the last sensor sample [s]
};

}  // namespace quadhil
