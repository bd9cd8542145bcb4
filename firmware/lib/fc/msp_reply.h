// The MSP handler's reply builders, shared by its translation units (msp_handler.cpp, the
// MultiWii settings in msp_settings.cpp, the config lock in msp_lock.cpp).
#pragma once
#include <stdint.h>
#include <string.h>

#include "msp_encoder.h"
#include "protocol_gen.h"

namespace fc {
namespace msp_reply {

template <class T>
T decode(const uint8_t* p) {
  T v;
  memcpy(&v, p, sizeof v);
  return v;
}

// Every reply through its generated packer: the fields go where protocol.toml puts them.
template <class T>
uint8_t reply(uint8_t* out, uint8_t cmd, const T& r) {
  return msp_seal(out, '>', cmd, proto::pack(r, out + kMspHeader));
}

inline uint8_t ack(uint8_t* out, uint8_t cmd) { return msp_seal(out, '>', cmd, 0); }
inline uint8_t refuse(uint8_t* out, uint8_t cmd) { return msp_seal(out, '!', cmd, 0); }

}  // namespace msp_reply
}  // namespace fc
