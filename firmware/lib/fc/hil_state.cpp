#include "hil_state.h"

#include <string.h>

#include "fastmath.h"

namespace fc {

static_assert(sizeof(State) == sizeof(proto::QhHilStateIn) - 1,
              "State mirrors the frame after seq");

// Roll and yaw lie in [-pi, pi] and pitch in [-pi/2, pi/2] (3-2-1 Euler ranges). The other fields
// may use the symmetric i16 range (+-32.767 SI units: beyond a test stand's rates, positions and
// speeds); INT16_MIN is refused so that negating or rotating a value cannot overflow.
bool hil_decode(const proto::QhHilStateIn& in, State& out) {
  if (in.roll < -kPiLsb || in.roll > kPiLsb || in.yaw < -kPiLsb || in.yaw > kPiLsb ||
      in.pitch < -kHalfPiLsb || in.pitch > kHalfPiLsb || in.p == INT16_MIN || in.q == INT16_MIN ||
      in.r == INT16_MIN || in.x == INT16_MIN || in.y == INT16_MIN || in.z == INT16_MIN ||
      in.vx == INT16_MIN || in.vy == INT16_MIN || in.vz == INT16_MIN) {
    return false;
  }
  memcpy(&out, &in.roll, sizeof out);
  return true;
}

}  // namespace fc
