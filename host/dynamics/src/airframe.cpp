#include "quadhil/airframe.hpp"

namespace quadhil {
namespace {

struct Mount {
  double x, y;  // position in units of arm_length
  double spin;  // +1: reaction torque along +b-hat z
};
constexpr std::array<Mount, 4> kMounts{{
    {-1.0, 0.0, -1.0},  // motor 1: rear, clockwise
    {0.0, 1.0, 1.0},    // motor 2: right, counter-clockwise
    {0.0, -1.0, 1.0},   // motor 3: left, counter-clockwise
    {1.0, 0.0, -1.0},   // motor 4: front, clockwise
}};

}  // namespace

Wrench Airframe::wrench(const std::array<Rotor, 4>& rotors) const {
  Wrench w;
  for (std::size_t i = 0; i < rotors.size(); ++i) {
    const double t = rotors[i].thrust();
    w.force.z -= t;
    w.moment.x -= kMounts[i].y * arm_length * t;
    w.moment.y += kMounts[i].x * arm_length * t;
    w.moment.z += kMounts[i].spin * rotors[i].torque();
  }
  return w;
}

}  // namespace quadhil
