#include "imu.h"

#include <Wire.h>

namespace {

constexpr uint8_t kAddress = 0x68;
constexpr uint8_t kWhoAmI = 0x75, kPwrMgmt1 = 0x6B, kConfig = 0x1A, kGyroConfig = 0x1B,
                  kAccelConfig = 0x1C, kAccelXoutH = 0x3B;
constexpr uint32_t kI2cClockHz = 400000;
constexpr uint32_t kWireTimeoutUs = 2000;  // a 14-byte read takes ~400 us at 400 kHz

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

void Mpu6050::body_counts(int16_t gyro[3], int16_t acc[3]) const {
  const auto negate = [](int16_t v) { return static_cast<int16_t>(v == INT16_MIN ? INT16_MAX : -v); };
  gyro[0] = gyro_[0];
  acc[0] = acc_[0];
  for (uint8_t i = 1; i < 3; ++i) {
    gyro[i] = negate(gyro_[i]);
    acc[i] = negate(acc_[i]);
  }
}

void Mpu6050::multiwii(int16_t acc[3], int16_t gyro[3]) const {
  for (uint8_t i = 0; i < 3; ++i) {
    acc[i] = static_cast<int16_t>(acc_[i] >> 3);
    gyro[i] = static_cast<int16_t>(gyro_[i] >> 2);
  }
}
