// MSP v1 frame writer: `$M` dir size cmd payload crc, crc = XOR of size, cmd and payload.
// dir is '>' for a reply, '!' for a refused or unknown command (size 0), '<' for a request.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

constexpr uint8_t kMspOverhead = 6;
constexpr uint8_t kMspFrameMax = kMspOverhead + proto::kMspPayloadMax;

// Writes the frame to out (size + 6 bytes) and returns its length.
uint8_t msp_encode(uint8_t* out, char dir, uint8_t cmd, const void* payload, uint8_t size);

}  // namespace fc
