#include "baro.h"

#include <Arduino.h>
#include <Wire.h>

namespace {

constexpr uint8_t kAddress = 0x77;
constexpr uint8_t kReset = 0x1E, kConvertD1 = 0x48, kConvertD2 = 0x58, kAdcRead = 0x00,
                  kPromRead = 0xA0;  // conversions at OSR 4096 (0.012 mbar RMS)
constexpr uint8_t kConversionMs = 10;  // the datasheet's 9.04 ms at OSR 4096, in whole ticks
constexpr uint8_t kResetMs = 3;        // PROM reload after a reset: 2.8 ms
// Temperature moves slowly: one conversion of it per this many of pressure keeps the
// pressure samples ~8 in 9 of the conversion slots.
constexpr uint8_t kPressuresPerTemperature = 8;

}  // namespace

bool Ms5611::command(uint8_t cmd) {
  Wire.beginTransmission(kAddress);
  Wire.write(cmd);
  return Wire.endTransmission() == 0;  // NACK is 2 on hardware, 3 under simavr: test != 0
}

bool Ms5611::read_adc(uint32_t& value) {
  if (!command(kAdcRead) || Wire.requestFrom(kAddress, static_cast<uint8_t>(3)) != 3) return false;
  value = 0;
  for (uint8_t i = 0; i < 3; ++i) value = value << 8 | static_cast<uint8_t>(Wire.read());
  return value != 0;  // 0: the conversion was not done (or never started)
}

bool Ms5611::begin() {
  present_ = false;
  if (!command(kReset)) return false;
  delay(kResetMs);
  uint16_t prom[fc::kBaroPromWords];
  for (uint8_t i = 0; i < fc::kBaroPromWords; ++i) {
    if (!command(kPromRead + 2 * i) || Wire.requestFrom(kAddress, static_cast<uint8_t>(2)) != 2) {
      return false;
    }
    const uint8_t hi = static_cast<uint8_t>(Wire.read());
    prom[i] = static_cast<uint16_t>(hi << 8 | static_cast<uint8_t>(Wire.read()));
  }
  present_ = comp_.load(prom);
  return present_;
}

bool Ms5611::poll(uint32_t now_ms) {
  if (!started_) {  // the first conversion: the temperature
    started_ = true;
    if (!command(kConvertD2)) ++errors_;
    started_ms_ = last_sample_ms_ = now_ms;
    return false;
  }
  if (now_ms - started_ms_ < kConversionMs) return false;
  uint32_t raw = 0;
  const bool ok = read_adc(raw);
  bool sample = false;
  if (!ok) {
    ++errors_;
  } else if (converting_pressure_) {
    if (have_temperature_) {
      pressure_x16_ = comp_.pressure_x16(raw);
      const uint32_t gap = now_ms - last_sample_ms_;
      elapsed_ms_ = gap > UINT8_MAX ? UINT8_MAX : static_cast<uint8_t>(gap);
      last_sample_ms_ = now_ms;
      ++samples_;
      sample = true;
    }
  } else {
    comp_.temperature(raw);
    have_temperature_ = true;
  }
  // The next conversion: temperature after a failure and every kPressuresPerTemperature.
  // A failed start shows as a zero result next time.
  converting_pressure_ = have_temperature_ && ok && !(converting_pressure_ &&
                                                      ++since_temperature_ >= kPressuresPerTemperature);
  if (!converting_pressure_) since_temperature_ = 0;
  if (!command(converting_pressure_ ? kConvertD1 : kConvertD2)) ++errors_;
  started_ms_ = now_ms;
  return sample;
}
