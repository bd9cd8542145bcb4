// PID with derivative on the measurement, in wire units with SI gains; the fixed-point
// implementation against a float reference.
#include <doctest.h>
#include <math.h>

#include <random>

#include "pid.h"

using fc::Gains;
using fc::Pid;

namespace {

// A loop in SI with fine LSBs: error and rate LSB 1e-3, output LSB 1e-3.
constexpr float kLsb = 1e-3f;

Pid make(const Gains& g, float dt = 0.01f) {
  Pid p;
  p.configure(g, dt, kLsb, kLsb, kLsb);
  return p;
}

// Output in SI units.
float si(int16_t out) { return out * kLsb; }

// The textbook float PID the fixed-point one must match.
struct Reference {
  Gains g;
  float dt, integ = 0.0f;
  float update(float e, float rate) {
    integ = fmaxf(-g.i_limit, fminf(g.i_limit, integ + g.ki * dt * e));
    return fmaxf(-g.out_limit, fminf(g.out_limit, g.kp * e + integ - g.kd * rate));
  }
};

}  // namespace

TEST_CASE("proportional term: kp * error in SI") {
  Pid p = make({2.0f, 0.0f, 0.0f, 0.0f, 100.0f});
  CHECK(si(p.update(500, 0)) == doctest::Approx(1.0f));  // 0.5 * 2
  CHECK(si(p.update(-250, 0)) == doctest::Approx(-0.5f));
}

TEST_CASE("derivative acts on the measured rate only: no kick on a setpoint step") {
  Pid p = make({0.0f, 0.0f, 3.0f, 0.0f, 100.0f});
  CHECK(p.update(1000, 0) == 0);                          // error step, measurement still
  CHECK(si(p.update(0, 200)) == doctest::Approx(-0.6f));  // measurement rising opposes
  CHECK(si(p.update(0, -200)) == doctest::Approx(0.6f));
}

TEST_CASE("integrator adds ki*dt*error per update and is clamped to +-i_limit") {
  Pid p = make({0.0f, 4.0f, 0.0f, 0.1f, 100.0f}, 0.01f);
  CHECK(si(p.update(1000, 0)) == doctest::Approx(0.04f));  // 4 * 0.01 * 1
  CHECK(si(p.update(1000, 0)) == doctest::Approx(0.08f));
  CHECK(si(p.update(1000, 0)) == doctest::Approx(0.1f));  // limited
  CHECK(si(p.update(1000, 0)) == doctest::Approx(0.1f));
  CHECK(si(p.update(-1000, 0)) == doctest::Approx(0.06f));  // unwinds at once from the limit
  for (int i = 0; i < 20; ++i) p.update(-1000, 0);
  CHECK(p.integrator() * kLsb == doctest::Approx(-0.1f));
  p.reset();
  CHECK(p.integrator() == 0.0f);
  CHECK(p.update(0, 0) == 0);
}

TEST_CASE("output is clamped to +-out_limit") {
  Pid p = make({100.0f, 0.0f, 0.0f, 0.0f, 5.0f});
  CHECK(si(p.update(1000, 0)) == doctest::Approx(5.0f));
  CHECK(si(p.update(-1000, 0)) == doctest::Approx(-5.0f));
}

TEST_CASE("errors beyond int16 saturate instead of wrapping") {
  Pid p = make({1.0f, 0.0f, 0.0f, 0.0f, 30.0f});
  CHECK(p.update(100000, 0) == 30000);
  CHECK(p.update(-100000, 0) == -30000);
}

TEST_CASE("retuning keeps the integrator inside the new limit") {
  Pid p = make({0.0f, 100.0f, 0.0f, 1.0f, 100.0f}, 0.01f);
  for (int i = 0; i < 5; ++i) p.update(1000, 0);
  CHECK(p.integrator() * kLsb == doctest::Approx(1.0f));
  p.configure({0.0f, 100.0f, 0.0f, 0.25f, 100.0f}, 0.01f, kLsb, kLsb, kLsb);
  CHECK(p.integrator() * kLsb == doctest::Approx(0.25f));
  p.configure({0.0f, 50.0f, 0.0f, 0.5f, 100.0f}, 0.01f, kLsb, kLsb, kLsb);
  CHECK(p.integrator() * kLsb == doctest::Approx(0.25f).epsilon(1e-4));
}

TEST_CASE("unit folding: output LSB scales gains and limits") {
  // Error in 1e-3 m, rate in 1e-3 m/s, output in 1e-4 rad (a position loop making a tilt).
  Pid p;
  p.configure({0.2f, 0.0f, 0.1f, 0.0f, 0.3f}, 0.008f, 1e-3f, 1e-3f, 1e-4f);
  CHECK(p.update(1000, 500) == 1500);  // 0.2 * 1 - 0.1 * 0.5 = 0.15 rad
  CHECK(p.update(10000, 0) == 3000);   // 0.3 rad
}

TEST_CASE("fixed point stays within one output LSB of a float PID, over random gains") {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  int worst = 0;
  for (int trial = 0; trial < 300; ++trial) {
    // Gains over five decades, in the attitude loops' units: error 1e-4 rad, rate 1e-3 rad/s,
    // output 1 us.
    auto decades = [&](float lo) { return lo * powf(10.0f, 5.0f * unit(rng)); };
    const Gains g = {decades(1.0f), decades(0.1f), decades(0.1f), 1000.0f * unit(rng),
                     1000.0f * unit(rng)};
    Pid p;
    p.configure(g, 0.008f, 1e-4f, 1e-3f, 1.0f);
    Reference ref{g, 0.008f};
    std::uniform_int_distribution<int> in(-20000, 20000);
    for (int k = 0; k < 200; ++k) {
      const int e = in(rng) / (1 + k % 50), rate = in(rng) / (1 + k % 30);
      const float want = ref.update(e * 1e-4f, rate * 1e-3f);
      const int got = p.update(e, static_cast<int16_t>(rate));
      worst = std::max(worst, static_cast<int>(fabsf(got - want) + 0.5f));
    }
  }
  CHECK(worst <= 1);
}

TEST_CASE("retuning to a much finer integrator unit clamps the kept integrator, sign intact") {
  // A full integrator under a coarse unit, then a tiny ki and i_limit: the new unit is ~2^20
  // finer, so the kept value exceeds int32 before the clamp to the new limit.
  Pid p = make({0.0f, 3000.0f, 0.0f, 900.0f, 1000.0f}, 0.01f);
  p.update(30000, 0);
  CHECK(p.integrator() * kLsb == doctest::Approx(900.0f));
  p.configure({0.0f, 0.001f, 0.0f, 0.002f, 1000.0f}, 0.01f, kLsb, kLsb, kLsb);
  CHECK(p.integrator() * kLsb == doctest::Approx(0.002f));
  p.configure({0.0f, 3000.0f, 0.0f, 900.0f, 1000.0f}, 0.01f, kLsb, kLsb, kLsb);
  p.update(-30000, 0);
  p.update(-30000, 0);
  p.configure({0.0f, 0.001f, 0.0f, 0.002f, 1000.0f}, 0.01f, kLsb, kLsb, kLsb);
  CHECK(p.integrator() * kLsb == doctest::Approx(-0.002f));
}
