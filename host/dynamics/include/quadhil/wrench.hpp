// The load-cell wrench: the dynamics input.
//
// Sign convention: (force, moment) is the wrench that the rotors and airframe exert ON THE
// VEHICLE, reduced to the load-cell point C (moment about C) and expressed in body axes B.
// It is what a tared load cell reads with the vehicle clamped: gravity is not in it (the
// dynamics add it), so a hovering quadrotor produces force = (0, 0, -m g) since z is down.
// At rest the vehicle pushes on the cell with exactly this wrench (tare removes the weight),
// so a cell reporting the load applied to it needs only the rotation into B; one reporting
// the reaction it exerts on the vehicle must also be negated by its calibration.
#pragma once

#include "quadhil/math.hpp"

namespace quadhil {

struct Wrench {
  Vec3 force;   // F_C [N], on b-hat x, y, z
  Vec3 moment;  // M_C about C [N m], on b-hat x, y, z
};

inline Wrench operator+(const Wrench& a, const Wrench& b) {
  return {a.force + b.force, a.moment + b.moment};
}
inline Wrench operator-(const Wrench& a, const Wrench& b) {
  return {a.force - b.force, a.moment - b.moment};
}
inline Wrench operator*(double s, const Wrench& a) { return {s * a.force, s * a.moment}; }
inline bool is_finite(const Wrench& w) { return is_finite(w.force) && is_finite(w.moment); }

}  // namespace quadhil
