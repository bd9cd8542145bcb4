// MPU-6050 on I2C (0x68). A sample is read without waiting: start_read() starts the 14-byte
// burst on the interrupt-driven bus (twi_bus.h) and finish_read() collects it on a later tick.
// A missing or stuck device never hangs the loop; under simavr without the chip begin() simply
// reports absence.
#pragma once
#include <stdint.h>

class Mpu6050 {
 public:
  bool begin();  // WHO_AM_I probe, then +-2000 deg/s, +-8 g, 42 Hz low-pass
  // Starts a sample's read; false (counted) if the bus is still busy.
  bool start_read();
  // The sample start_read() asked for, waiting (bounded) for a transfer still under way: true
  // with it; false (counted) if it failed or timed out (the bus is then reset). reading(): a
  // read is waiting to be collected.
  bool finish_read();
  bool reading() const { return reading_; }
  bool present() const { return present_; }
  uint16_t errors() const { return errors_; }

  // The last sample in body axes (x forward, y right, z down), in the chip's counts (16.4 per
  // deg/s, 4096 per g). The chip is assumed mounted x forward, z up, so body = (x, -y, -z) of
  // the chip (-32768 negates to 32767).
  void body_counts(int16_t gyro[3], int16_t acc[3]) const;
  // The last sample in chip axes, scaled like MultiWii's RAW_IMU (acc 512 per g, gyro ~4 per
  // deg/s).
  void multiwii(int16_t acc[3], int16_t gyro[3]) const;
  // The accelerometer's zero (chip counts; ACC_CALIBRATION's, kept in the config), taken off
  // every sample from the next one on; raw_acc(): the last sample without it.
  void use_acc_zero(const int16_t* zero) { acc_zero_ = zero; }
  const int16_t* raw_acc() const { return acc_raw_; }

 private:
  bool write_reg(uint8_t reg, uint8_t value);

  uint8_t burst_[14];  // accel x, y, z, temperature, gyro x, y, z: big-endian, as the bus fills it
  int16_t acc_[3] = {}, gyro_[3] = {}, acc_raw_[3] = {};
  const int16_t* acc_zero_ = nullptr;  // set by setup(), before the first read
  uint16_t errors_ = 0;
  bool present_ = false, reading_ = false;
};
