// Plus-configuration airframe (paper Fig. 6 and Eq. 12, docs/design.md "Mixer").
//
// Motor i (1..4, index i-1 in arrays) sits at arm_length from the vertical axis through C:
// motor 1 rear (-x), motor 2 right (+y), motor 3 left (-y), motor 4 front (+x). Motors 2 and 3
// spin counter-clockwise seen from above, so their reaction torque yaws the body nose-right
// (+b-hat z); motors 1 and 4 spin clockwise (-b-hat z). With thrust T_i along -b-hat z at
// r_i = (x_i, y_i, h) from C, r_i x F_i = (-y_i T_i, x_i T_i, 0) for any rotor height h, so
// the mixer's positive UY, UP, UR give positive moments about b-hat z, y, x.
#pragma once

#include <array>

#include "quadhil/rotor.hpp"
#include "quadhil/wrench.hpp"

namespace quadhil {

struct Airframe {
  double arm_length = 0.225;  // [m] (0.45 m frame)

  // The rotors' wrench on the vehicle at C, in B (the tared load-cell reading, see wrench.hpp).
  Wrench wrench(const std::array<Rotor, 4>& rotors) const;
};

}  // namespace quadhil
