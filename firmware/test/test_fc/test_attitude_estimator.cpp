// The fixed-point attitude estimator: its integer trigonometry against libm, and the filter on
// synthetic MPU-6050 counts (held tilts, a gyro bias, spins, accelerations to be ignored).
#include <doctest.h>
#include <math.h>

#include <random>

#include "attitude_estimator.h"

using fc::AttitudeEstimator;

namespace {

constexpr double kGyroPerRadS = 16.4 * 180.0 / M_PI;
constexpr double kAccPerG = 4096.0;
constexpr int kRate = 250;

int16_t counts(double v) { return static_cast<int16_t>(lround(v)); }

// One sample of a vehicle at rest at roll phi, pitch theta with body rates w (rad/s), the
// accelerometer reading `g_load` g of specific force (1 at rest).
void sample(AttitudeEstimator& f, double phi, double theta, const double w[3], double g_load = 1.0,
            const double bias[3] = nullptr) {
  const double down[3] = {-sin(theta), sin(phi) * cos(theta), cos(phi) * cos(theta)};
  int16_t gyro[3], acc[3];
  for (int i = 0; i < 3; ++i) {
    gyro[i] = counts((w[i] + (bias ? bias[i] : 0.0)) * kGyroPerRadS);
    acc[i] = counts(-g_load * down[i] * kAccPerG);
  }
  f.update(gyro, acc);
}

double deg(int16_t wire) { return wire * 1e-4 * 180.0 / M_PI; }

fc::State state(const AttitudeEstimator& f) {
  fc::State s{};
  f.write(s);
  return s;
}

const double kStill[3] = {0.0, 0.0, 0.0};

}  // namespace

TEST_CASE("atan2_lsb matches atan2 within 1.5e-4 rad all round") {
  double worst = 0.0;
  for (int k = 0; k < 3600; ++k) {
    const double a = -M_PI + (k + 0.5) * (2.0 * M_PI / 3600);
    for (double r : {1.0, 1000.0, 30000.0, 1.0e9}) {
      const int32_t y = static_cast<int32_t>(lround(r * sin(a)));
      const int32_t x = static_cast<int32_t>(lround(r * cos(a)));
      const double want = atan2(static_cast<double>(y), static_cast<double>(x));
      double err = fabs(fc::atan2_lsb(y, x) * 1e-4 - want);
      if (err > M_PI) err = fabs(err - 2.0 * M_PI);
      if (r >= 1000.0 && err > worst) worst = err;
    }
  }
  CHECK(worst < 1.5e-4);
  CHECK(fc::atan2_lsb(0, 0) == 0);
  CHECK(fc::atan2_lsb(0, -5) == 31416);
  CHECK(fc::atan2_lsb(7, 0) == 15708);
}

TEST_CASE("ratio_q15 is the exact quotient (n << 15) / d") {
  std::mt19937 rng(2);
  int wrong = 0;
  uint32_t first_n = 0, first_d = 0;
  for (int k = 0; k < 200000; ++k) {
    uint16_t d = static_cast<uint16_t>(k < 1000 ? k % 40 + 1 : rng() % 65535 + 1);
    uint16_t n = static_cast<uint16_t>(k % 7 == 0 ? d : rng() % (d + 1u));
    if (fc::ratio_q15(n, d) != (static_cast<uint32_t>(n) << 15) / d) {
      if (!wrong++) first_n = n, first_d = d;
    }
  }
  INFO("first wrong: n " << first_n << ", d " << first_d);
  CHECK(wrong == 0);
}

TEST_CASE("isqrt32 is floor(sqrt)") {
  // one assertion for the lot: pio runs doctest reporting every passed assertion
  std::mt19937 rng(1);
  int wrong = 0;
  uint32_t first_wrong = 0;
  // small values, the squares at the top of the range and beside them, then random ones
  const uint32_t edges[] = {0xFFFFFFFFu, 0xFFFE0001u, 0xFFFE0000u, 0xFFFE0002u,
                            0x40000000u, 0x3FFFFFFFu, 0x10000u,    0xFFFFu};
  for (int k = 0; k < 20000; ++k) {
    const uint32_t v = k < 1000 ? static_cast<uint32_t>(k) : k < 1008 ? edges[k - 1000] : rng();
    const uint64_t r = fc::isqrt32(v);
    if (r * r > v || (r + 1) * (r + 1) <= v) {
      if (!wrong++) first_wrong = v;
    }
  }
  INFO("first wrong value: " << first_wrong);
  CHECK(wrong == 0);
}

TEST_CASE("the first sample sets the tilt; a held tilt stays within 0.05 deg") {
  const double tilts[4][2] = {{0.0, 0.0}, {0.3, 0.0}, {-0.2, 0.4}, {0.1, -1.2}};
  for (const auto& t : tilts) {
    AttitudeEstimator f;
    for (int k = 0; k < 5 * kRate; ++k) sample(f, t[0], t[1], kStill);
    const fc::State s = state(f);
    CHECK(fabs(deg(s.roll) - t[0] * 180.0 / M_PI) < 0.05);
    CHECK(fabs(deg(s.pitch) - t[1] * 180.0 / M_PI) < 0.05);
    CHECK(s.p == 0);
    CHECK(s.q == 0);
    CHECK(s.r == 0);
  }
}

TEST_CASE("a gyro bias is learnt: the estimate converges to it and the attitude stays level") {
  const double bias[3] = {0.035, -0.026, 0.0};  // rad/s: 2 and -1.5 deg/s
  AttitudeEstimator f;
  double worst_late = 0.0;
  for (int k = 0; k < 120 * kRate; ++k) {
    sample(f, 0.0, 0.0, kStill, 1.0, bias);
    const fc::State s = state(f);
    if (k > 60 * kRate) worst_late = fmax(worst_late, fmax(fabs(deg(s.roll)), fabs(deg(s.pitch))));
  }
  for (int i = 0; i < 2; ++i) {
    CHECK(f.bias()[i] / 16777216.0 / kGyroPerRadS == doctest::Approx(bias[i]).epsilon(0.02));
  }
  CHECK(worst_late < 0.05);
  const fc::State s = state(f);
  CHECK(abs(s.p) <= 1);  // the corrected rate is the true one (zero), within 1 mrad/s
  CHECK(abs(s.q) <= 1);
}

TEST_CASE("the integral removes the offset a proportional-only pull would leave") {
  // A 2 deg/s bias judged at 30 s (six of the filter's 5 s time constants): within 0.25 deg,
  // where the proportional pull alone would hold it at bias / kp ~ 5 deg.
  const double bias[3] = {0.035, 0.0, 0.0};
  AttitudeEstimator f;
  for (int k = 0; k < 30 * kRate; ++k) sample(f, 0.0, 0.0, kStill, 1.0, bias);
  CHECK(fabs(deg(state(f).roll)) < 0.25);
}

TEST_CASE("a spin follows the gyro; the rates are reported in wire units") {
  AttitudeEstimator f;
  for (int k = 0; k < kRate; ++k) sample(f, 0.0, 0.0, kStill);
  const double w[3] = {0.0, 20.0 * M_PI / 180.0, 0.0};
  double theta = 0.0;
  for (int k = 0; k < kRate / 2; ++k) {
    theta += w[1] / kRate;
    sample(f, 0.0, theta, w, 1.0);
  }
  const fc::State s = state(f);
  CHECK(fabs(deg(s.pitch) - 10.0) < 0.1);
  CHECK(abs(s.q - 349) <= 1);  // 20 deg/s in mrad/s
}

TEST_CASE("accelerations beyond the gate leave the estimate to the gyro") {
  AttitudeEstimator f;
  for (int k = 0; k < kRate; ++k) sample(f, 0.0, 0.0, kStill);
  // Level and still, but the accelerometer reads a 1.3 g pull 20 degrees off: no pull at all.
  for (int k = 0; k < 5 * kRate; ++k) sample(f, 0.35, 0.0, kStill, 1.3);
  CHECK(abs(state(f).roll) <= 1);
  // Within the gate (1.1 g), the pull acts, more slowly than at 1 g.
  AttitudeEstimator a, b;
  for (int k = 0; k < 2 * kRate; ++k) {
    sample(a, 0.0, 0.0, kStill);
    sample(b, 0.0, 0.0, kStill);
  }
  for (int k = 0; k < kRate; ++k) {
    sample(a, 0.35, 0.0, kStill, 1.0);
    sample(b, 0.35, 0.0, kStill, 1.1);
  }
  CHECK(state(a).roll > state(b).roll);
  CHECK(state(b).roll > 200);
}

TEST_CASE("yaw integrates the z rate and wraps at +-pi") {
  AttitudeEstimator f;
  for (int k = 0; k < kRate; ++k) sample(f, 0.0, 0.0, kStill);
  const double w[3] = {0.0, 0.0, 1.0};
  for (int k = 0; k < 2 * kRate; ++k) sample(f, 0.0, 0.0, w);
  CHECK(fabs(state(f).yaw * 1e-4 - 2.0) < 2e-3);
  for (int k = 0; k < 2 * kRate; ++k) sample(f, 0.0, 0.0, w);
  CHECK(fabs(state(f).yaw * 1e-4 - (4.0 - 2.0 * M_PI)) < 4e-3);
}
