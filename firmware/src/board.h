// The AVR side of fc::Board, plus the boot-time captures it reports: the reset cause (MCUSR,
// saved before anything clears it) and the stack high-water mark (RAM painted at boot).
#pragma once
#include <stdint.h>

#include "baro.h"
#include "config.h"
#include "imu.h"
#include "msp_handler.h"

class AvrBoard : public fc::Board {
 public:
  AvrBoard(const Mpu6050& imu, const Ms5611& baro);  // a global: constructed after the paint

  void raw_imu(proto::RawImuOut& out) override;
  uint16_t i2c_errors() override { return imu_.errors(); }
  uint16_t stack_free() override;  // as of the last completed watch_stack() sweep
  void watch_stack();              // once per tick
  uint8_t reset_cause() override;
  uint32_t build_hash() override;  // build_hash.cpp
  uint8_t vbat() override;         // battery.h
  void save_config(const fc::Config& c) override;
  void save_lock(bool locked, uint32_t key) override;
  void baro(proto::QhBaroOut& out) override;

  static proto::ConfigStatus load_config(fc::Config& c);
  static bool load_lock(uint32_t& key);

 private:
  const Mpu6050& imu_;
  const Ms5611& baro_;
  const uint8_t* deepest_;  // lowest painted byte found overwritten (stack reach)
  const uint8_t* cursor_;   // the sweep's next byte, from the end of .bss up to deepest_
};
