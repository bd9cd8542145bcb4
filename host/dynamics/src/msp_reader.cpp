#include "quadhil/msp_reader.hpp"

#include <stdexcept>

namespace quadhil {

void MspReader::feed(const std::uint8_t* data, std::size_t len, std::vector<MspFrame>& out) {
  buffer.append(reinterpret_cast<const char*>(data), len);
  std::size_t pos = 0;  // everything before pos is consumed
  for (;;) {
    const std::size_t start = buffer.find("$M", pos);
    if (start == std::string::npos) {
      // The last byte may be the '$' of a frame that the next call completes.
      if (buffer.size() > pos + 1) pos = buffer.size() - 1;
      break;
    }
    pos = start;
    if (buffer.size() - pos < 5) break;
    const char direction = buffer[pos + 2];
    const auto size = static_cast<std::uint8_t>(buffer[pos + 3]);
    const auto cmd = static_cast<std::uint8_t>(buffer[pos + 4]);
    if (direction != '<' && direction != '>' && direction != '!') {
      pos += 2;
      continue;
    }
    if (buffer.size() - pos < 6u + size) break;
    std::uint8_t crc = size ^ cmd;
    for (std::size_t i = 0; i < size; ++i) crc ^= static_cast<std::uint8_t>(buffer[pos + 5 + i]);
    if (crc == static_cast<std::uint8_t>(buffer[pos + 5 + size])) {
      out.push_back({direction, cmd, buffer.substr(pos + 5, size)});
    } else {
      ++bad_checksums;
      out.push_back({'b', cmd, {}});
    }
    pos += 6u + size;
  }
  buffer.erase(0, pos);
}

void msp_encode(std::uint8_t cmd, const std::uint8_t* payload, std::size_t len, char direction,
                std::string& out) {
  if (len > 255) throw std::invalid_argument("MSP v1 payload is at most 255 bytes");
  const auto size = static_cast<std::uint8_t>(len);
  std::uint8_t crc = size ^ cmd;
  out += "$M";
  out += direction;
  out += static_cast<char>(size);
  out += static_cast<char>(cmd);
  for (std::size_t i = 0; i < len; ++i) {
    out += static_cast<char>(payload[i]);
    crc ^= payload[i];
  }
  out += static_cast<char>(crc);
}

}  // namespace quadhil
