#include "quadhil/rotor.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadhil {

void RotorParams::validate() const {
  const bool finite = std::isfinite(pwm_min_us) && std::isfinite(pwm_max_us) &&
                      std::isfinite(omega_max) && std::isfinite(kt) &&
                      std::isfinite(torque_ratio) && std::isfinite(tau);
  if (!finite) throw std::invalid_argument("rotor parameters must be finite");
  if (!(pwm_min_us < pwm_max_us))
    throw std::invalid_argument("rotor: pwm_min_us must be < pwm_max_us");
  if (!(omega_max > 0.0)) throw std::invalid_argument("rotor: omega_max must be > 0");
  if (!(kt >= 0.0)) throw std::invalid_argument("rotor: kt must be >= 0");
  if (!(torque_ratio >= 0.0)) throw std::invalid_argument("rotor: torque_ratio must be >= 0");
  if (!(tau > 0.0)) throw std::invalid_argument("rotor: tau must be > 0");
}

Rotor::Rotor(const RotorParams& params) : params_(params) { params_.validate(); }

double Rotor::commanded_speed(double pulse_us) const {
  const double u = (pulse_us - params_.pwm_min_us) / (params_.pwm_max_us - params_.pwm_min_us);
  return params_.omega_max * std::clamp(u, 0.0, 1.0);
}

void Rotor::advance(double pulse_us, double h) {
  omega_ += (commanded_speed(pulse_us) - omega_) * -std::expm1(-h / params_.tau);
}

void Rotor::set_speed(double omega) {
  if (!(std::isfinite(omega) && omega >= 0.0))
    throw std::invalid_argument("rotor speed must be finite and >= 0");
  omega_ = omega;
}

}  // namespace quadhil
