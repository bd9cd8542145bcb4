#include "quadhil/hil_frame.hpp"

#include <cmath>

#include "quadhil/msp_reader.hpp"

namespace quadhil {

bool encode_hil_frame(const HilFrameLayout& layout, const StateVector& state, std::uint8_t seq,
                      std::string& out) {
  std::uint8_t payload[1 + 2 * 12];
  payload[0] = seq;
  for (std::size_t i = 0; i < 12; ++i) {
    // nearbyint in the default rounding mode rounds half to even, as numpy's rint.
    const double raw = std::nearbyint(state[layout.wire_index[i]] * layout.inv_lsb[i]);
    if (!(std::fabs(raw) <= 32767.0)) return false;
    const auto v = static_cast<std::uint16_t>(static_cast<std::int16_t>(raw));
    payload[1 + 2 * i] = static_cast<std::uint8_t>(v & 0xFF);
    payload[2 + 2 * i] = static_cast<std::uint8_t>(v >> 8);
  }
  msp_encode(layout.id, payload, sizeof payload, '<', out);
  return true;
}

}  // namespace quadhil
