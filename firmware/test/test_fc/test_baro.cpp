// The MS5611 compensation against the datasheet's worked example and its CRC-4 against AN520's,
// and the altitude / climb-rate filter on synthetic barometer and accelerometer samples.
#include <doctest.h>
#include <math.h>

#include <random>

#include "altitude_estimator.h"
#include "baro_compensation.h"

using fc::AltitudeEstimator;
using fc::BaroCompensation;

namespace {

// The datasheet's example coefficients C1..C6; word 0 and the serial code are arbitrary.
uint16_t prom[fc::kBaroPromWords] = {0x0070, 40127, 36924, 23317, 23282, 33464, 28312, 0x5a30};

void seal(uint16_t p[fc::kBaroPromWords]) { p[7] = (p[7] & 0xFFF0) | fc::baro_prom_crc(p); }

// The standard atmosphere: pressure (Pa) at altitude h (m).
double isa_pa(double h) { return 101325.0 * pow(1.0 - 2.25577e-5 * h, 5.25588); }

constexpr int kImuHz = 250;
constexpr double kG = 9.80665;

// The IMU sample of a level vehicle with upward acceleration a (m/s^2), accelerometer biased.
void level_imu(AltitudeEstimator& f, double a, double acc_bias = 0.0) {
  const int16_t acc[3] = {0, 0, static_cast<int16_t>(lround(-(kG + a + acc_bias) / kG * 4096.0))};
  const int32_t down[3] = {0, 0, INT32_C(1) << 30};
  f.imu(acc, down);
}

int32_t x16(double pa) { return static_cast<int32_t>(lround(pa * 16.0)); }

}  // namespace

TEST_CASE("CRC-4 of the PROM: AN520's algorithm, a flipped bit detected") {
  uint16_t p[fc::kBaroPromWords];
  for (int i = 0; i < fc::kBaroPromWords; ++i) p[i] = prom[i];
  seal(p);
  BaroCompensation c;
  CHECK(c.load(p));
  // AN520's CRC example: the PROM 0x3132 0x3334 ... 0x3f40 (crc nibble 0) gives 0xB.
  uint16_t an520[fc::kBaroPromWords] = {0x3132, 0x3334, 0x3536, 0x3738,
                                        0x3940, 0x4142, 0x4344, 0x4500};
  CHECK(fc::baro_prom_crc(an520) == 0xB);
  p[3] ^= 0x0100;
  CHECK_FALSE(c.load(p));
}

TEST_CASE("compensation: the datasheet's worked example") {
  uint16_t p[fc::kBaroPromWords];
  for (int i = 0; i < fc::kBaroPromWords; ++i) p[i] = prom[i];
  seal(p);
  BaroCompensation c;
  REQUIRE(c.load(p));
  c.temperature(8569150);
  CHECK(c.temp_cdeg() == 2007);                     // 20.07 deg C
  CHECK((c.pressure_x16(9085466) >> 4) == 100009);  // 1000.09 mbar
}

TEST_CASE("compensation: second order below 20 and -15 deg C, against the formulas in double") {
  uint16_t p[fc::kBaroPromWords];
  for (int i = 0; i < fc::kBaroPromWords; ++i) p[i] = prom[i];
  seal(p);
  BaroCompensation c;
  REQUIRE(c.load(p));
  for (uint32_t d2 : {8569150u, 8000000u, 7000000u, 6500000u}) {
    const double dt = d2 - 33464.0 * 256;
    double temp = floor(2000 + dt * 28312 / 8388608.0);  // an integer, as OFF2 and SENS2 see it
    double off = 36924.0 * 65536 + 23282.0 * dt / 128;
    double sens = 40127.0 * 32768 + 23317.0 * dt / 256;
    if (temp < 2000) {
      double off2 = 5 * (temp - 2000) * (temp - 2000) / 2, sens2 = off2 / 2;
      if (temp < -1500) {
        off2 += 7 * (temp + 1500) * (temp + 1500);
        sens2 += 11 * (temp + 1500) * (temp + 1500) / 2;
      }
      temp -= dt * dt / 2147483648.0;
      off -= off2;
      sens -= sens2;
    }
    c.temperature(d2);
    CHECK(fabs(c.temp_cdeg() - temp) <= 1.0);
    for (uint32_t d1 : {6000000u, 9085466u, 11000000u}) {
      const double pa = (d1 * sens / 2097152.0 - off) / 32768.0;
      CHECK(fabs(c.pressure_x16(d1) / 16.0 - pa) <= 0.1);
    }
  }
}

TEST_CASE("altitude: at rest the estimate stays at the origin") {
  AltitudeEstimator f;
  CHECK_FALSE(f.ready());
  for (int i = 0; i < 10 * kImuHz; ++i) {
    level_imu(f, 0.0);
    if (i % 3 == 0) f.baro(x16(isa_pa(100.0)), 12);
  }
  CHECK(f.ready());
  CHECK(f.z() == 0);
  CHECK(f.vz() == 0);
}

TEST_CASE("altitude: a climb is tracked in height and rate, an accelerometer bias estimated") {
  AltitudeEstimator f;
  std::mt19937 rng(1);
  std::normal_distribution<double> baro_noise(0.0, 1.2);  // Pa: the MS5611's at OSR 4096
  const double bias = 0.3;                                // m/s^2 on the accelerometer
  double h = 0.0, v = 0.0, worst = 0.0, worst_v = 0.0;
  for (int i = 0; i < 30 * kImuHz; ++i) {
    const double t = static_cast<double>(i) / kImuHz;
    // rest 10 s, then 2 s up at 0.5 m/s^2, 2 s down, then hold 1 m
    const double a = t >= 10 && t < 12 ? 0.5 : t >= 12 && t < 14 ? -0.5 : 0.0;
    level_imu(f, a, bias);
    v += a / kImuHz;
    h += v / kImuHz;
    if (i % 3 == 0) f.baro(x16(isa_pa(50.0 + h) + baro_noise(rng)), 12);
    if (i == 9 * kImuHz) f.zero();  // as on arming: the origin is the settled estimate
    if (t > 9) {
      worst = fmax(worst, fabs(-f.z() * 1e-3 - h));
      worst_v = fmax(worst_v, fabs(-f.vz() * 1e-3 - v));
    }
  }
  CHECK(h == doctest::Approx(2.0).epsilon(1e-6));  // 0.5 * 0.5 * 2^2 * 2
  CHECK(worst < 0.08);  // throughout, noise and all (measured 0.055 m, 0.052 m/s)
  CHECK(worst_v < 0.08);
  CHECK(f.accel_bias() / 65536.0 == doctest::Approx(bias).epsilon(0.05));
}

TEST_CASE("altitude: zero() makes the present height the origin") {
  AltitudeEstimator f;
  for (int i = 0; i < 20 * kImuHz; ++i) {
    level_imu(f, 0.0);
    if (i % 3 == 0) f.baro(x16(isa_pa(i < 5 * kImuHz ? 0.0 : 3.0)), 12);
  }
  CHECK(f.z() == doctest::Approx(-3000).epsilon(0.01));
  f.zero();
  CHECK(f.z() == 0);
}
