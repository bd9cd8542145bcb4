#include "imu.h"

#include "twi_bus.h"

namespace {

constexpr uint8_t kAddress = 0x68;
constexpr uint8_t kWhoAmI = 0x75, kPwrMgmt1 = 0x6B, kConfig = 0x1A, kGyroConfig = 0x1B,
                  kAccelConfig = 0x1C;
constexpr uint8_t kAccelXoutH = 0x3B;  // the burst's first register (static: the bus reads it)
constexpr uint32_t kI2cClockHz = 400000;

}  // namespace

bool Mpu6050::write_reg(uint8_t reg, uint8_t value) {
  const uint8_t b[2] = {reg, value};
  return twi::transfer(kAddress, b, 2, nullptr, 0) == twi::Result::done;
}

bool Mpu6050::begin() {
  twi::begin(kI2cClockHz);
  uint8_t who = 0;
  present_ = twi::transfer(kAddress, &kWhoAmI, 1, &who, 1) == twi::Result::done &&
             who == kAddress && write_reg(kPwrMgmt1, 0x01) &&  // clock from the X gyro's PLL
             write_reg(kConfig, 0x03) &&                       // 42 Hz low-pass
             write_reg(kGyroConfig, 0x18) &&                   // +-2000 deg/s
             write_reg(kAccelConfig, 0x10);                    // +-8 g
  return present_;
}

bool Mpu6050::start_read() {
  reading_ = twi::start(kAddress, &kAccelXoutH, 1, burst_, sizeof burst_);
  if (!reading_) ++errors_;
  return reading_;
}

bool Mpu6050::finish_read() {
  reading_ = false;
  // A 14-byte burst takes ~0.5 ms and a tick is 1 ms, so it is normally long done; only a tick
  // that started it late (behind a long drain) and ran into the next one waits for the rest.
  if (twi::wait() != twi::Result::done) {
    ++errors_;
    return false;
  }
  const uint8_t* b = burst_;
  for (uint8_t i = 0; i < 3; ++i) {
    acc_raw_[i] = static_cast<int16_t>(b[2 * i] << 8 | b[2 * i + 1]);
    const int32_t a = static_cast<int32_t>(acc_raw_[i]) - acc_zero_[i];
    acc_[i] = static_cast<int16_t>(a > INT16_MAX ? INT16_MAX : (a < -INT16_MAX ? -INT16_MAX : a));
    gyro_[i] = static_cast<int16_t>(b[8 + 2 * i] << 8 | b[9 + 2 * i]);
  }
  return true;
}

void Mpu6050::body_counts(int16_t gyro[3], int16_t acc[3]) const {
  const auto negate = [](int16_t v) {
    return static_cast<int16_t>(v == INT16_MIN ? INT16_MAX : -v);
  };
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
