#include "msp_encoder.h"

#include <string.h>

namespace fc {

uint8_t msp_encode(uint8_t* out, char dir, uint8_t cmd, const void* payload, uint8_t size) {
  out[0] = '$';
  out[1] = 'M';
  out[2] = static_cast<uint8_t>(dir);
  out[3] = size;
  out[4] = cmd;
  if (size) memcpy(out + 5, payload, size);
  uint8_t crc = static_cast<uint8_t>(size ^ cmd);
  for (uint8_t i = 0; i < size; ++i) crc ^= out[5 + i];
  out[5 + size] = crc;
  return static_cast<uint8_t>(size + kMspOverhead);
}

}  // namespace fc
