// MS5611-01BA compensation, the datasheet's integer arithmetic: the PROM's factory coefficients
// C1..C6 turn the raw 24-bit temperature (D2) and pressure (D1) conversions into 0.01 deg C and
// pressure, with the second-order terms below 20 deg C. The temperature terms change only with
// D2, so they are computed once per temperature conversion and reused for every pressure.
#pragma once
#include <stdint.h>

namespace fc {

constexpr uint8_t kBaroPromWords = 8;  // word 0 factory data, 1..6 C1..C6, 7 serial and CRC-4

// AN520's CRC-4 over the eight PROM words (word 7's low nibble, the CRC itself, taken as 0).
uint8_t baro_prom_crc(const uint16_t prom[kBaroPromWords]);

class BaroCompensation {
 public:
  // The coefficients of a PROM read; false (nothing kept) when its CRC-4 does not match.
  bool load(const uint16_t prom[kBaroPromWords]);
  // A temperature conversion: TEMP and the pressure terms OFF and SENS at that temperature.
  void temperature(uint32_t d2);
  // A pressure conversion at the last temperature: pressure in Pa / 16. The datasheet's P
  // (0.01 mbar = 1 Pa) is this >> 4: its final 2^-15 is taken as 2^-11, keeping four bits
  // the 24-bit conversion resolves (1 count of D1 is ~0.02 Pa).
  int32_t pressure_x16(uint32_t d1) const;
  int32_t temp_cdeg() const { return temp_; }  // 0.01 deg C

 private:
  uint16_t c_[7] = {};  // C1..C6 at 1..6
  int32_t temp_ = 0;
  int64_t off_ = 0, sens_ = 0;
};

}  // namespace fc
