#include "msp_encoder.h"

namespace fc {

uint8_t msp_encode(uint8_t* out, char dir, uint8_t cmd, const void* payload, uint8_t size) {
  out[0] = '$';
  out[1] = 'M';
  out[2] = static_cast<uint8_t>(dir);
  out[3] = size;
  out[4] = cmd;
  // Copied and summed in one pass: the telemetry reply is the largest frame of a HIL period.
  const uint8_t* in = static_cast<const uint8_t*>(payload);
  uint8_t* to = out + 5;
  uint8_t crc = static_cast<uint8_t>(size ^ cmd);
  for (uint8_t i = size; i; --i) {
    const uint8_t b = *in++;
    *to++ = b;
    crc ^= b;
  }
  *to = crc;
  return static_cast<uint8_t>(size + kMspOverhead);
}

}  // namespace fc
