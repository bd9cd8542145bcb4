// The QH_HIL_STATE frame of the native lockstep loop: a sequence byte and the twelve state
// components as int16 LSBs. The layout (message id, which state component each wire field
// carries, the LSB of each) is handed over by quadhil/loop/native.py, which reads it from
// protocol.toml, so it is written down only there.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace quadhil {

using StateVector = std::array<double, 12>;  // quadhil.state order: x y z vx vy vz roll .. r

struct HilFrameLayout {
  std::uint8_t id = 0;
  std::array<int, 12> wire_index{};  // state component of each wire field
  std::array<double, 12> inv_lsb{};  // 1 / LSB of each wire field
};

// Appends the frame of state with sequence number seq to out and returns true; returns false
// (out unchanged) when a component is not finite or beyond +-32767 LSB (the firmware rejects
// INT16_MIN so every value can be negated).
bool encode_hil_frame(const HilFrameLayout& layout, const StateVector& state, std::uint8_t seq,
                      std::string& out);

}  // namespace quadhil
