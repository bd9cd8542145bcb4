// MPU-6050 on I2C (0x68), read by polling. Wire's timeout keeps a missing or stuck device from
// hanging the loop; under simavr there is no device at all and begin() simply reports absence.
#pragma once
#include <stdint.h>

class Mpu6050 {
 public:
  bool begin();  // WHO_AM_I probe, then +-2000 deg/s, +-8 g, 42 Hz low-pass
  bool read();   // one sample of all six axes; false (counted) on a bus error
  bool present() const { return present_; }
  uint16_t errors() const { return errors_; }

  // The last sample in body axes (x forward, y right, z down), in the chip's counts (16.4 per
  // deg/s, 4096 per g). The chip is assumed mounted x forward, z up, so body = (x, -y, -z) of
  // the chip (-32768 negates to 32767).
  void body_counts(int16_t gyro[3], int16_t acc[3]) const;
  // The last sample in chip axes, scaled like MultiWii's RAW_IMU (acc 512 per g, gyro ~4 per
  // deg/s).
  void multiwii(int16_t acc[3], int16_t gyro[3]) const;

 private:
  bool write_reg(uint8_t reg, uint8_t value);
  bool read_regs(uint8_t reg, uint8_t* buf, uint8_t n);

  int16_t acc_[3] = {}, gyro_[3] = {};
  uint16_t errors_ = 0;
  bool present_ = false;
};
