// MSP v1 framing on the host side of the native lockstep loop: the byte-stream parser, frame
// for frame the Python FrameParser's (quadhil/board/msp.py), and the frame encoder.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace quadhil {

struct MspFrame {
  char direction;  // '<', '>', '!', or 'b' for a frame that failed its checksum
  std::uint8_t cmd;
  std::string payload;  // empty for a bad frame
};

class MspReader {
 public:
  // Appends the frames completed by data to out; a partial frame waits for the next call.
  void feed(const std::uint8_t* data, std::size_t len, std::vector<MspFrame>& out);

  std::string buffer;  // bytes not yet part of a complete frame
  std::uint64_t bad_checksums = 0;
};

// The complete `$M<direction>` frame of cmd with payload (at most 255 bytes), appended to out.
void msp_encode(std::uint8_t cmd, const std::uint8_t* payload, std::size_t len, char direction,
                std::string& out);

}  // namespace quadhil
