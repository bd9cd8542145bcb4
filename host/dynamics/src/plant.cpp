#include "quadhil/plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadhil {
namespace {

std::array<Rotor, 4> make_rotors(const std::array<RotorParams, 4>& p) {
  return {Rotor(p[0]), Rotor(p[1]), Rotor(p[2]), Rotor(p[3])};
}

void advance(std::array<Rotor, 4>& rotors, const std::array<double, 4>& pulse_us, double h) {
  for (std::size_t i = 0; i < rotors.size(); ++i) rotors[i].advance(pulse_us[i], h);
}

}  // namespace

Plant::Plant(const PlantParams& params)
    : params_(params),
      body_(params.body, params.substeps),
      rotors_(make_rotors(params.rotors)),
      sensor_(params.sensor) {
  if (!(std::isfinite(params.airframe.arm_length) && params.airframe.arm_length > 0.0))
    throw std::invalid_argument("arm_length must be finite and > 0");
  sensor_.reset(wrench_true());
}

void Plant::step(const std::array<double, 4>& pulse_us, double dt) {
  if (!(std::isfinite(dt) && dt > 0.0)) throw std::invalid_argument("dt must be finite and > 0");
  for (double us : pulse_us)
    if (!std::isfinite(us)) throw std::invalid_argument("motor pulse widths must be finite");

  std::array<Rotor, 4> rotors = rotors_;
  LoadCellSensor sensor = sensor_;
  const double period = sensor.period();
  const double tolerance = 1e-9 * period;  // absorbs rounding of dt against the sample period
  double since = since_sample_;
  double remaining = dt;
  while (since + remaining >= period - tolerance) {
    const double h = std::max(0.0, period - since);
    advance(rotors, pulse_us, h);
    sensor.sample(params_.airframe.wrench(rotors));
    remaining = std::max(0.0, remaining - h);
    since = 0.0;
  }
  advance(rotors, pulse_us, remaining);

  body_.step(sensor.measured(), dt);  // throws before anything is committed
  rotors_ = rotors;
  sensor_ = sensor;
  since_sample_ = since + remaining;
}

void Plant::reset(const State& state, const std::array<double, 4>& rotor_speed) {
  std::array<Rotor, 4> rotors = rotors_;
  for (std::size_t i = 0; i < rotors.size(); ++i) rotors[i].set_speed(rotor_speed[i]);
  body_.reset(state);
  rotors_ = rotors;
  sensor_.reset(wrench_true());
  since_sample_ = 0.0;
}

std::array<double, 4> Plant::rotor_speed() const {
  return {rotors_[0].speed(), rotors_[1].speed(), rotors_[2].speed(), rotors_[3].speed()};
}

}  // namespace quadhil
