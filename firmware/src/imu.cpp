#include "imu.h"

#include <Wire.h>

#include "fastmath.h"

namespace {

constexpr uint8_t kAddress = 0x68;
constexpr uint8_t kWhoAmI = 0x75, kPwrMgmt1 = 0x6B, kConfig = 0x1A, kGyroConfig = 0x1B,
                  kAccelConfig = 0x1C, kAccelXoutH = 0x3B;
constexpr uint32_t kI2cClockHz = 400000;
constexpr uint32_t kWireTimeoutUs = 2000;  // a 14-byte read takes ~400 us at 400 kHz
constexpr float kAccLsbPerG = 4096.0f;     // +-8 g
constexpr float kGyroRadPerLsb = fc::kPi / 180.0f / 16.4f;  // +-2000 deg/s

}  // namespace

bool Mpu6050::write_reg(uint8_t reg, uint8_t value) {
  Wire.beginTransmission(kAddress);
  Wire.write(reg);
  Wire.write(value);
  return Wire.endTransmission() == 0;  // NACK is 2 on hardware, 3 under simavr: test != 0
}

bool Mpu6050::read_regs(uint8_t reg, uint8_t* buf, uint8_t n) {
  Wire.beginTransmission(kAddress);
  Wire.write(reg);
  if (Wire.endTransmission(false) != 0) return false;
  if (Wire.requestFrom(kAddress, n) != n) return false;
  for (uint8_t i = 0; i < n; ++i) buf[i] = static_cast<uint8_t>(Wire.read());
  return true;
}

bool Mpu6050::begin() {
  Wire.begin();
  Wire.setClock(kI2cClockHz);
  Wire.setWireTimeout(kWireTimeoutUs, true);
  uint8_t who = 0;
  present_ = read_regs(kWhoAmI, &who, 1) && who == kAddress &&
             write_reg(kPwrMgmt1, 0x01) &&    // clock from the X gyro's PLL
             write_reg(kConfig, 0x03) &&      // 42 Hz low-pass
             write_reg(kGyroConfig, 0x18) &&  // +-2000 deg/s
             write_reg(kAccelConfig, 0x10);   // +-8 g
  return present_;
}

bool Mpu6050::read() {
  uint8_t b[14];  // accel x, y, z, temperature, gyro x, y, z: big-endian
  if (!read_regs(kAccelXoutH, b, sizeof b)) {
    ++errors_;
    return false;
  }
  for (uint8_t i = 0; i < 3; ++i) {
    acc_[i] = static_cast<int16_t>(b[2 * i] << 8 | b[2 * i + 1]);
    gyro_[i] = static_cast<int16_t>(b[8 + 2 * i] << 8 | b[9 + 2 * i]);
  }
  return true;
}

void Mpu6050::body(float gyro[3], float acc[3]) const {
  static const int8_t kSign[3] = {1, -1, -1};
  for (uint8_t i = 0; i < 3; ++i) {
    gyro[i] = kSign[i] * gyro_[i] * kGyroRadPerLsb;
    acc[i] = kSign[i] * acc_[i] * (1.0f / kAccLsbPerG);
  }
}

void Mpu6050::multiwii(int16_t acc[3], int16_t gyro[3]) const {
  for (uint8_t i = 0; i < 3; ++i) {
    acc[i] = static_cast<int16_t>(acc_[i] >> 3);
    gyro[i] = static_cast<int16_t>(gyro_[i] >> 2);
  }
}
