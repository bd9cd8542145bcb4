#include "mixer.h"

namespace fc {

void mix(const Control& u, uint16_t idle_us, uint16_t max_us, Motors& out) {
  // Signed 16-bit throughout: on the AVR, int is 16 bits and uint16_t arithmetic is unsigned.
  const int16_t idle = static_cast<int16_t>(idle_us), top = static_cast<int16_t>(max_us);
  int16_t d[4] = {static_cast<int16_t>(-u.uy - u.up), static_cast<int16_t>(u.uy - u.ur),
                  static_cast<int16_t>(u.uy + u.ur), static_cast<int16_t>(-u.uy + u.up)};
  int16_t lo = d[0], hi = d[0];
  for (int16_t v : d) {
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  const int16_t range = static_cast<int16_t>(top - idle);
  if (hi - lo > range) {
    // One division, only while saturated: scale the differential part into the range (Q16).
    const int32_t k = (static_cast<int32_t>(range) << 16) / (hi - lo);
    for (int16_t& v : d) v = static_cast<int16_t>((v * k) >> 16);
    lo = static_cast<int16_t>((lo * k) >> 16);
    hi = static_cast<int16_t>((hi * k) >> 16);
  }
  int16_t col = u.uz;
  if (col > top - hi) col = static_cast<int16_t>(top - hi);
  if (col < idle - lo) col = static_cast<int16_t>(idle - lo);
  for (uint8_t i = 0; i < 4; ++i) {
    int16_t p = static_cast<int16_t>(col + d[i]);  // the clamp absorbs the scaling's rounding
    if (p < idle) p = idle;
    if (p > top) p = top;
    out.us[i] = static_cast<uint16_t>(p);
  }
}

Motors motors_off(uint16_t min_us) {
  Motors m;
  for (uint16_t& v : m.us) v = min_us;
  return m;
}

}  // namespace fc
