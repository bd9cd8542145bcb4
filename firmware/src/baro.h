// MS5611 barometer on I2C (0x77, CSB low), beside the MPU-6050 as on MultiWii's CRIUS AIOP
// boards, on the same interrupt-driven bus (twi_bus.h). poll() each tick starts a conversion,
// comes back once its time is up and reads it, so the loop never waits on a conversion. The
// bus transfers themselves are blocking (twi::transfer, bounded): the ADC read and the next
// conversion's command take ~0.2 ms once per 10 ms conversion, run while the bus is idle
// between the IMU's collected read and its next one; without the wait the two would need a
// second transfer in flight or a tick each, stretching the 10 ms conversion cycle. A chip
// that does not answer at boot, or whose PROM fails its CRC, is absent and never polled.
#pragma once
#include <stdint.h>

#include "baro_compensation.h"

class Ms5611 {
 public:
  bool begin();  // after Mpu6050::begin() (starts the bus): reset, PROM, CRC-4; uses delay()
  // Every tick while the barometer is used; true when a new pressure sample is ready. A bus
  // still busy defers the poll to the next tick.
  bool poll(uint32_t now_ms);
  // A conversion still under way, so poll() would return false at once: inline, the tick's
  // common case is this compare instead of a call (~180 cycles on 9 ticks of 10).
  bool converting(uint32_t now_ms) const {
    return started_ && now_ms - started_ms_ < kConversionMs;
  }
  bool present() const { return present_; }
  int32_t pressure_x16() const { return pressure_x16_; }   // Pa / 16
  int32_t temp_cdeg() const { return comp_.temp_cdeg(); }  // 0.01 deg C
  uint16_t samples() const { return samples_; }            // pressure samples, wrapping
  uint16_t errors() const { return errors_; }              // failed transfers, zero results
  uint8_t elapsed_ms() const { return elapsed_ms_; }       // since the previous sample

 private:
  static constexpr uint8_t kConversionMs = 10;  // the datasheet's 9.04 ms at OSR 4096, in ticks

  bool command(uint8_t cmd);
  bool read(uint8_t cmd, uint8_t n, uint32_t& value);

  fc::BaroCompensation comp_;
  int32_t pressure_x16_ = 0;
  uint32_t started_ms_ = 0, last_sample_ms_ = 0;
  uint16_t samples_ = 0, errors_ = 0;
  uint8_t since_temperature_ = 0;  // pressure conversions since the last temperature one
  uint8_t elapsed_ms_ = 0;
  bool started_ = false, converting_pressure_ = false, have_temperature_ = false;
  bool present_ = false;
};
