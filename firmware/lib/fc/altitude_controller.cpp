#include "altitude_controller.h"

namespace fc {

// z is down, so altitude = -z and its rate is -vz: the altitude error (-z_target) - (-z) is
// z - z_target. vz is never INT16_MIN (hil_state.cpp), so -vz fits.
int16_t altitude_control(Pid& alt, const State& s, int16_t z_target, uint16_t hover_us) {
  const int16_t climb = static_cast<int16_t>(-s.vz);
  const int16_t trim = alt.update(static_cast<int32_t>(s.z) - z_target, climb);
  return static_cast<int16_t>(hover_us + trim);
}

}  // namespace fc
