#include "baro.h"

#include <Arduino.h>

#include "twi_bus.h"

namespace {

constexpr uint8_t kAddress = 0x77;
constexpr uint8_t kReset = 0x1E, kConvertD1 = 0x48, kConvertD2 = 0x58, kAdcRead = 0x00,
                  kPromRead = 0xA0;  // conversions at OSR 4096 (0.012 mbar RMS)
constexpr uint8_t kResetMs = 3;      // PROM reload after a reset: 2.8 ms
// Temperature moves slowly: one conversion of it per this many of pressure keeps the
// pressure samples ~8 in 9 of the conversion slots.
constexpr uint8_t kPressuresPerTemperature = 8;

}  // namespace

bool Ms5611::command(uint8_t cmd) {
  return twi::transfer(kAddress, &cmd, 1, nullptr, 0) == twi::Result::done;
}

// A command, then after a repeated start its n-byte answer (ADC result or PROM word), MSB first.
bool Ms5611::read(uint8_t cmd, uint8_t n, uint32_t& value) {
  uint8_t b[3];
  if (twi::transfer(kAddress, &cmd, 1, b, n) != twi::Result::done) return false;
  value = 0;
  for (uint8_t i = 0; i < n; ++i) value = value << 8 | b[i];
  return true;
}

bool Ms5611::begin() {
  present_ = false;
  if (!command(kReset)) return false;
  delay(kResetMs);
  uint16_t prom[fc::kBaroPromWords];
  for (uint8_t i = 0; i < fc::kBaroPromWords; ++i) {
    uint32_t word;
    if (!read(kPromRead + 2 * i, 2, word)) return false;
    prom[i] = static_cast<uint16_t>(word);
  }
  present_ = comp_.load(prom);
  return present_;
}

bool Ms5611::poll(uint32_t now_ms) {
  if (!twi::idle()) return false;  // an IMU read still in flight: next tick, never abort it
  if (!started_) {                 // the first conversion: the temperature
    started_ = true;
    if (!command(kConvertD2)) ++errors_;
    started_ms_ = last_sample_ms_ = now_ms;
    return false;
  }
  if (converting(now_ms)) return false;
  uint32_t raw = 0;
  const bool ok = read(kAdcRead, 3, raw) && raw != 0;  // 0: the conversion was not done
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
  converting_pressure_ =
      have_temperature_ && ok &&
      !(converting_pressure_ && ++since_temperature_ >= kPressuresPerTemperature);
  if (!converting_pressure_) since_temperature_ = 0;
  if (!command(converting_pressure_ ? kConvertD1 : kConvertD2)) ++errors_;
  started_ms_ = now_ms;
  return sample;
}
