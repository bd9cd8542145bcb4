#include "msp_encoder.h"

#include <string.h>

namespace fc {

uint8_t msp_encode(uint8_t* out, char dir, uint8_t cmd, const void* payload, uint8_t size) {
  if (size) memcpy(out + kMspHeader, payload, size);  // payload may be null when empty
  return msp_seal(out, dir, cmd, size);
}

uint8_t msp_seal(uint8_t* out, char dir, uint8_t cmd, uint8_t size) {
  out[0] = '$';
  out[1] = 'M';
  out[2] = static_cast<uint8_t>(dir);
  out[3] = size;
  out[4] = cmd;
  const uint8_t* p = out + kMspHeader;
  uint8_t crc = static_cast<uint8_t>(size ^ cmd);
  for (uint8_t i = size; i; --i) crc ^= *p++;
  out[kMspHeader + size] = crc;
  return static_cast<uint8_t>(size + kMspOverhead);
}

}  // namespace fc
