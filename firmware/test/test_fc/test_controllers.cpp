// The nested controller: sign chain of docs/design.md ("Frames and signs"), yaw rotation and wrap,
// altitude convention, setpoint modes; the Q15 sine table.
#include <doctest.h>
#include <math.h>

#include "config.h"
#include "controller.h"
#include "fastmath.h"

using doctest::Approx;
using fc::AttitudeTarget;
using fc::Control;
using fc::Controller;
using fc::Setpoint;
using fc::State;

namespace {

constexpr float kDt = 1.0f / proto::kHilRateHz;

int16_t rad(float v) { return static_cast<int16_t>(lroundf(v / proto::kLsbAngle)); }
int16_t m(float v) { return static_cast<int16_t>(lroundf(v / proto::kLsbPos)); }

Controller make() {
  fc::Config c;
  fc::config_defaults(c);
  Controller ctl;
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) ctl.configure(i, c.gains[i], kDt);
  return ctl;
}

Setpoint position_sp(float x, float y, float z = 0.0f, float yaw = 0.0f) {
  return Setpoint{proto::Mode::position, m(x), m(y), m(z), rad(yaw), 0, 0};
}

const proto::LoopDefaults& d(uint8_t loop) { return proto::kLoopDefaults[loop]; }

// Outputs are truncated to whole LSB or us: compare within one.
bool near(int32_t got, float want) { return fabsf(static_cast<float>(got) - want) <= 1.0f; }

}  // namespace

TEST_CASE("fast sin/cos: Q15 within 4e-4 of sin and cos over [-pi, pi]") {
  float worst = 0.0f;
  for (int32_t a = -fc::kPiLsb; a <= fc::kPiLsb; a += 7) {
    const float x = a * proto::kLsbAngle;
    worst = fmaxf(worst, fabsf(fc::sin_q15(static_cast<int16_t>(a)) / 32767.0f - sinf(x)));
    worst = fmaxf(worst, fabsf(fc::cos_q15(static_cast<int16_t>(a)) / 32767.0f - cosf(x)));
  }
  CHECK(worst < 4e-4f);
  CHECK(fc::sin_q15(rad(fc::kPi / 2)) == 32767);
  CHECK(fc::cos_q15(0) == 32767);
  CHECK(fc::sin_q15(0) == 0);
}

TEST_CASE("round_q15 is (v + 2^14) >> 15 for every sign and magnitude") {
  // Q15 products of the heading rotation and the trajectory's interpolation, and their edges.
  const int32_t edges[] = {0,
                           1,
                           -1,
                           0x3FFF,
                           0x4000,
                           -0x4000,
                           -0x4001,
                           0x7FFF,
                           -0x8000,
                           0xBFFF,
                           0xC000,
                           -0xC000,
                           -0xC001,
                           INT32_MAX - 0x4000,
                           INT32_MIN,
                           2 * 32767 * 32767,
                           -2 * 32767 * 32767};
  for (int32_t v : edges) CHECK(fc::round_q15(v) == (v + 0x4000) >> 15);
  // A fixed pseudo-random walk over the whole range, counted (PlatformIO's runner parses every
  // assertion's output).
  uint32_t x = 12345;
  int wrong = 0;
  for (int i = 0; i < 100000; ++i) {
    x = x * 1664525u + 1013904223u;
    const int32_t v = static_cast<int32_t>(x) / 2;  // v + 2^14 stays inside int32
    wrong += fc::round_q15(v) != (v + 0x4000) >> 15;
  }
  CHECK(wrong == 0);
}

TEST_CASE("yaw wrap takes the short way across +-pi") {
  const int32_t wrapped = fc::wrap_pi(rad(170.0f * fc::kPi / 180) - rad(-170.0f * fc::kPi / 180));
  CHECK(near(wrapped, -20.0f * fc::kPi / 180 / proto::kLsbAngle));  // 340 deg -> -20 deg
  CHECK(fc::wrap_pi(1000) == 1000);
}

TEST_CASE("sign chain: yaw 0, target ahead -> nose down; target right -> right side down") {
  Controller ctl = make();
  const State s = {};
  Control u = ctl.update(s, position_sp(0.5f, 0.0f), proto::kHoverUs);
  CHECK(ctl.target().pitch < 0);
  CHECK(near(ctl.target().pitch, -d(proto::kLoopPosX).kp * 0.5f / proto::kLsbAngle));
  CHECK(ctl.target().roll == 0);
  CHECK(u.up < 0);  // the pitch loop then pushes the nose down

  ctl = make();
  u = ctl.update(s, position_sp(0.0f, 0.5f), proto::kHoverUs);
  CHECK(ctl.target().roll > 0);
  CHECK(ctl.target().pitch == 0);
  CHECK(u.ur > 0);
}

TEST_CASE("the position error is rotated into the heading frame") {
  State s = {};
  s.yaw = rad(fc::kPi / 2);  // nose east
  Controller ctl = make();
  ctl.update(s, position_sp(0.0f, 0.5f, 0.0f, fc::kPi / 2), proto::kHoverUs);  // target east
  CHECK(ctl.target().pitch < 0);                                               // ahead
  CHECK(abs(ctl.target().roll) <= 2);

  ctl = make();
  ctl.update(s, position_sp(0.5f, 0.0f, 0.0f, fc::kPi / 2), proto::kHoverUs);  // target north
  CHECK(abs(ctl.target().pitch) <= 2);
  CHECK(ctl.target().roll < 0);  // to the left of an east-facing vehicle

  ctl = make();
  s.yaw = 0;
  s.vx = 1000;  // moving forward at 1 m/s with no error: the D term tilts back
  ctl.update(s, position_sp(0.0f, 0.0f), proto::kHoverUs);
  CHECK(ctl.target().pitch > 0);
}

TEST_CASE("position loops are bounded by out_limit") {
  Controller ctl = make();
  ctl.update(State{}, position_sp(30.0f, -30.0f), proto::kHoverUs);
  CHECK(near(ctl.target().pitch, -d(proto::kLoopPosX).out_limit / proto::kLsbAngle));
  CHECK(near(ctl.target().roll, -d(proto::kLoopPosY).out_limit / proto::kLsbAngle));
}

TEST_CASE("attitude loops: error drives a positive moment, the measured rate damps it") {
  Controller ctl = make();
  State s = {};
  const Setpoint sp = {proto::Mode::attitude, 0, 0, 0, 0, rad(0.1f), rad(-0.1f)};
  Control u = ctl.update(s, sp, proto::kHoverUs);
  const proto::LoopDefaults& r = d(proto::kLoopRoll);
  CHECK(near(u.ur, r.kp * 0.1f + r.ki * kDt * 0.1f));
  CHECK(u.up < 0);
  CHECK(u.uy == 0);

  ctl = make();
  s.p = 1000;  // rolling right at 1 rad/s, on target
  const Setpoint level = {proto::Mode::attitude, 0, 0, 0, 0, 0, 0};
  u = ctl.update(s, level, proto::kHoverUs);
  CHECK(near(u.ur, -r.kd * 1.0f));
}

TEST_CASE("yaw loop: the error is wrapped") {
  Controller ctl = make();
  State s = {};
  s.yaw = rad(-170.0f * fc::kPi / 180);
  const Setpoint sp = {proto::Mode::attitude, 0, 0, 0, rad(170.0f * fc::kPi / 180), 0, 0};
  const Control u = ctl.update(s, sp, proto::kHoverUs);
  CHECK(u.uy < 0);  // turn left by 20 deg rather than right by 340
  const proto::LoopDefaults& y = d(proto::kLoopYaw);
  const float e = -20.0f * fc::kPi / 180;
  CHECK(near(u.uy, y.kp * e + y.ki * kDt * e));
}

TEST_CASE("attitude loops are bounded by out_limit") {
  Controller ctl = make();
  const Setpoint sp = {proto::Mode::attitude, 0, 0, 0, rad(-1.5f), rad(1.5f), rad(-1.5f)};
  const Control u = ctl.update(State{}, sp, proto::kHoverUs);
  CHECK(near(u.ur, d(proto::kLoopRoll).out_limit));
  CHECK(near(u.up, -d(proto::kLoopPitch).out_limit));
  CHECK(near(u.uy, -d(proto::kLoopYaw).out_limit));
}

TEST_CASE("altitude: z is down, UZ = hover_us + PID on altitude") {
  Controller ctl = make();
  State s = {};
  const Setpoint hold = {proto::Mode::attitude, 0, 0, 0, 0, 0, 0};
  CHECK(ctl.update(s, hold, proto::kHoverUs).uz == proto::kHoverUs);

  const Setpoint up = {proto::Mode::attitude, 0, 0, m(-1.0f), 0, 0, 0};  // 1 m altitude
  const Control u = ctl.update(s, up, proto::kHoverUs);
  const proto::LoopDefaults& a = d(proto::kLoopAlt);
  CHECK(near(u.uz, proto::kHoverUs + a.kp * 1.0f + a.ki * kDt * 1.0f));

  ctl = make();
  s.vz = 500;  // sinking at 0.5 m/s: the D term adds thrust
  CHECK(near(ctl.update(s, hold, proto::kHoverUs).uz, proto::kHoverUs + a.kd * 0.5f));
}

TEST_CASE("modes: attitude mode ignores x, y; position mode ignores roll, pitch setpoints") {
  Controller ctl = make();
  const Setpoint att = {proto::Mode::attitude, m(5.0f), m(5.0f), 0, 0, rad(0.2f), rad(0.1f)};
  ctl.update(State{}, att, proto::kHoverUs);
  CHECK(ctl.target().roll == rad(0.2f));
  CHECK(ctl.target().pitch == rad(0.1f));

  Setpoint pos = att;
  pos.mode = proto::Mode::position;
  pos.x = pos.y = 0;
  ctl.update(State{}, pos, proto::kHoverUs);
  CHECK(ctl.target().roll == 0);
  CHECK(ctl.target().pitch == 0);
}

TEST_CASE("reset clears every integrator; reset_position only the outer ones") {
  Controller ctl = make();
  const Setpoint sp = position_sp(1.0f, 1.0f, -1.0f, 0.5f);
  for (int i = 0; i < 10; ++i) ctl.update(State{}, sp, proto::kHoverUs);
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) CHECK(ctl.pid(i).integrator() != 0.0f);
  ctl.reset_position();
  CHECK(ctl.pid(proto::kLoopPosX).integrator() == 0.0f);
  CHECK(ctl.pid(proto::kLoopPosY).integrator() == 0.0f);
  CHECK(ctl.pid(proto::kLoopAlt).integrator() != 0.0f);
  ctl.reset();
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) CHECK(ctl.pid(i).integrator() == 0.0f);
}
