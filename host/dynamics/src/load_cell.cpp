#include "quadhil/load_cell.hpp"

#include <cmath>
#include <stdexcept>

namespace quadhil {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool non_negative(const Vec3& v) { return v.x >= 0.0 && v.y >= 0.0 && v.z >= 0.0; }

}  // namespace

void SensorParams::validate() const {
  if (!(std::isfinite(rate_hz) && rate_hz > 0.0))
    throw std::invalid_argument("sensor: rate_hz must be finite and > 0");
  if (!(lowpass_hz > 0.0)) throw std::invalid_argument("sensor: lowpass_hz must be > 0");
  if (!(is_finite(noise_std) && non_negative(noise_std.force) && non_negative(noise_std.moment)))
    throw std::invalid_argument("sensor: noise_std must be finite and >= 0");
  if (!is_finite(bias)) throw std::invalid_argument("sensor: bias must be finite");
}

LoadCellSensor::LoadCellSensor(const SensorParams& params)
    : params_(params), alpha_(0.0), rng_(params.seed) {
  params_.validate();
  alpha_ = -std::expm1(-2.0 * kPi * params_.lowpass_hz / params_.rate_hz);
}

void LoadCellSensor::reset(const Wrench& truth) {
  rng_ = Rng(params_.seed);
  y_ = truth + params_.bias;
}

Vec3 LoadCellSensor::noise(const Vec3& std_dev) {
  const double x = rng_.normal(), y = rng_.normal(), z = rng_.normal();
  return hadamard(std_dev, {x, y, z});
}

void LoadCellSensor::sample(const Wrench& truth) {
  const Wrench raw{truth.force + params_.bias.force + noise(params_.noise_std.force),
                   truth.moment + params_.bias.moment + noise(params_.noise_std.moment)};
  y_ = y_ + alpha_ * (raw - y_);
}

}  // namespace quadhil
