// One ESC + motor + propeller, the source of the virtual load cell's wrench.
//
// The ESC maps its pulse width linearly to a commanded rotor speed: 0 at or below pwm_min_us,
// omega_max at or above pwm_max_us. The rotor follows with a first-order lag (time constant
// tau). Thrust T = kt w^2 acts along -b-hat z; the reaction torque on the airframe is
// Q = torque_ratio T (its direction is set by the spin, see airframe.hpp). Rotor gyroscopic
// effects are neglected, as in the paper (assumption 2).
#pragma once

namespace quadhil {

struct RotorParams {
  double pwm_min_us = 1000.0;            // no thrust at or below [us]
  double pwm_max_us = 2000.0;            // full command [us]
  double omega_max = 1100.0;             // rotor speed at full command [rad/s]
  double kt = 30.0 / (1100.0 * 1100.0);  // [N s^2/rad^2]: 30 N at full command, 4 x 30 = the
                                         // paper's 120 N maximum total thrust (3S battery)
  double torque_ratio = 0.016;           // Q / T [m]
  double tau = 0.05;                     // speed time constant [s]

  // Throws std::invalid_argument unless all finite, pwm_min_us < pwm_max_us, omega_max > 0,
  // kt >= 0, torque_ratio >= 0, tau > 0.
  void validate() const;
};

class Rotor {
 public:
  explicit Rotor(const RotorParams& params = RotorParams{});

  double commanded_speed(double pulse_us) const;  // steady-state speed for a held pulse
  void advance(double pulse_us, double h);        // exact over h for a held pulse
  void set_speed(double omega);                   // finite and >= 0, else std::invalid_argument

  double speed() const { return omega_; }
  double thrust() const { return params_.kt * omega_ * omega_; }
  double torque() const { return params_.torque_ratio * thrust(); }

 private:
  RotorParams params_;
  double omega_ = 0.0;
};

}  // namespace quadhil
