// MSP v1 frame writer: `$M` dir size cmd payload crc, crc = XOR of size, cmd and payload.
// dir is '>' for a reply, '!' for a refused or unknown command (size 0), '<' for a request.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

constexpr uint8_t kMspOverhead = 6;
constexpr uint8_t kMspHeader = 5;  // `$M` dir size cmd: the payload starts here
constexpr uint8_t kMspFrameMax = kMspOverhead + proto::kMspPayloadMax;

// Writes the frame to out (size + 6 bytes) and returns its length.
uint8_t msp_encode(uint8_t* out, char dir, uint8_t cmd, const void* payload, uint8_t size);
// The same for a payload already at out + kMspHeader (a generated packer's).
uint8_t msp_seal(uint8_t* out, char dir, uint8_t cmd, uint8_t size);

}  // namespace fc
