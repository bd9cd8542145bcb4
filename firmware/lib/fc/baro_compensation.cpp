#include "baro_compensation.h"

namespace fc {

uint8_t baro_prom_crc(const uint16_t prom[kBaroPromWords]) {
  uint16_t rem = 0;
  for (uint8_t i = 0; i < 2 * kBaroPromWords; ++i) {
    const uint16_t w = i / 2 == 7 ? prom[7] & 0xFF00 : prom[i / 2];
    rem ^= (i & 1) ? w & 0xFF : w >> 8;
    for (uint8_t b = 0; b < 8; ++b) {
      rem = (rem & 0x8000) ? static_cast<uint16_t>(rem << 1) ^ 0x3000
                           : static_cast<uint16_t>(rem << 1);
    }
  }
  return static_cast<uint8_t>(rem >> 12 & 0xF);
}

bool BaroCompensation::load(const uint16_t prom[kBaroPromWords]) {
  if ((prom[7] & 0xF) != baro_prom_crc(prom)) return false;
  for (uint8_t i = 1; i <= 6; ++i) c_[i] = prom[i];
  return true;
}

void BaroCompensation::temperature(uint32_t d2) {
  const int32_t dt = static_cast<int32_t>(d2) - (static_cast<int32_t>(c_[5]) << 8);
  int32_t temp = 2000 + static_cast<int32_t>((static_cast<int64_t>(dt) * c_[6]) >> 23);
  int64_t off = (static_cast<int64_t>(c_[2]) << 16) + ((static_cast<int64_t>(c_[4]) * dt) >> 7);
  int64_t sens = (static_cast<int64_t>(c_[1]) << 15) + ((static_cast<int64_t>(c_[3]) * dt) >> 8);
  if (temp < 2000) {  // second order
    const int64_t cold = static_cast<int64_t>(temp - 2000) * (temp - 2000);
    int64_t off2 = 5 * cold / 2, sens2 = 5 * cold / 4;
    if (temp < -1500) {
      const int64_t frozen = static_cast<int64_t>(temp + 1500) * (temp + 1500);
      off2 += 7 * frozen;
      sens2 += 11 * frozen / 2;
    }
    temp -= static_cast<int32_t>((static_cast<int64_t>(dt) * dt) >> 31);
    off -= off2;
    sens -= sens2;
  }
  temp_ = temp;
  off_ = off;
  sens_ = sens;
}

int32_t BaroCompensation::pressure_x16(uint32_t d1) const {
  return static_cast<int32_t>((((static_cast<int64_t>(d1) * sens_) >> 21) - off_) >> 11);
}

}  // namespace fc
