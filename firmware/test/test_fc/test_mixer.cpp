// Paper Eq. 12 row by row, saturation that keeps attitude authority, and the sign chain from a
// moment command to the motors that make it (the geometry of docs/design.md, "Mixer").
#include <doctest.h>

#include <initializer_list>

#include "mixer.h"

using fc::Control;
using fc::mix;
using fc::Motors;

namespace {

constexpr uint16_t kIdle = proto::kMotorIdleUs, kMax = proto::kMotorMaxUs;
constexpr int16_t kZ = 1400;  // a collective well inside the range

Motors run(int16_t ur, int16_t up, int16_t uy, int16_t uz = kZ) {
  Motors m;
  mix(Control{ur, up, uy, uz}, kIdle, kMax, m);
  return m;
}

void check(const Motors& m, int a, int b, int c, int d) {
  CHECK(m.us[0] == a);
  CHECK(m.us[1] == b);
  CHECK(m.us[2] == c);
  CHECK(m.us[3] == d);
}

int spread(const Motors& m) {
  int lo = m.us[0], hi = m.us[0];
  for (uint16_t v : m.us) {
    lo = v < lo ? v : lo;
    hi = v > hi ? v : hi;
  }
  return hi - lo;
}

}  // namespace

TEST_CASE("Eq. 12, one input at a time") {
  check(run(0, 0, 0), kZ, kZ, kZ, kZ);                       // UZ: all four
  check(run(50, 0, 0), kZ, kZ - 50, kZ + 50, kZ);            // UR: -PWM2 +PWM3
  check(run(0, 50, 0), kZ - 50, kZ, kZ, kZ + 50);            // UP: -PWM1 +PWM4
  check(run(0, 0, 50), kZ - 50, kZ + 50, kZ + 50, kZ - 50);  // UY: -1 +2 +3 -4
  check(run(10, 20, 30), kZ - 30 - 20, kZ + 30 - 10, kZ + 30 + 10, kZ - 30 + 20);
}

TEST_CASE("sign chain: each positive U speeds up the motors that make that moment") {
  // Motor 4 front, 1 rear: nose up (+pitch) needs 4 up, 1 down.
  Motors m = run(0, 40, 0);
  CHECK(m.us[3] > m.us[0]);
  // Motor 3 left, 2 right: right side down (+roll) needs 3 up, 2 down.
  m = run(40, 0, 0);
  CHECK(m.us[2] > m.us[1]);
  // Motors 2, 3 spin CCW: their reaction torque yaws nose right (+yaw).
  m = run(0, 0, 40);
  CHECK(m.us[1] > m.us[0]);
  CHECK(m.us[2] > m.us[3]);
}

TEST_CASE("saturation at the top: the collective moves down, the moments stay whole") {
  const Motors m = run(100, 0, 0, 1990);
  check(m, 1900, 1800, 2000, 1900);
  CHECK(m.us[2] - m.us[1] == 200);
}

TEST_CASE("saturation at the bottom: the collective moves up to keep the floor at idle") {
  const Motors m = run(0, 150, 0, 1000);
  check(m, kIdle, kIdle + 150, kIdle + 150, kIdle + 300);
}

TEST_CASE("a spread wider than the range is scaled to fit, ratios kept") {
  const Motors m = run(400, 0, 400, 1500);  // PWM1..4 differential: -400, 0, 800, -400
  CHECK(spread(m) <= kMax - kIdle);
  CHECK(spread(m) >= kMax - kIdle - 2);
  CHECK(m.us[2] >= kMax - 1);
  CHECK(m.us[0] <= kIdle + 1);
  CHECK(m.us[0] == m.us[3]);
  // motor 2 sits a third of the way up, as its differential does
  CHECK(m.us[1] - m.us[0] == doctest::Approx((m.us[2] - m.us[0]) / 3.0).epsilon(0.01));
}

TEST_CASE("every output stays inside [idle, max] for extreme inputs") {
  for (int16_t u : {-1000, -300, 0, 300, 1000}) {
    for (int16_t z : {0, 900, 1500, 2500, 3200}) {
      const Motors m = run(u, static_cast<int16_t>(-u), u, z);
      for (uint16_t v : m.us) {
        CHECK(v >= kIdle);
        CHECK(v <= kMax);
      }
    }
  }
}

TEST_CASE("disarmed: every motor at motor_min") {
  check(fc::motors_off(proto::kMotorMinUs), proto::kMotorMinUs, proto::kMotorMinUs,
        proto::kMotorMinUs, proto::kMotorMinUs);
}
