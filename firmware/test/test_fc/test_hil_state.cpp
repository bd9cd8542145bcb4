// QH_HIL_STATE decode and validation, and what the stabilizer does with a frame per source.
#include <doctest.h>
#include <string.h>

#include "config.h"
#include "fastmath.h"
#include "hil_state.h"
#include "stabilizer.h"

using fc::State;

namespace {

proto::QhHilStateIn frame() {
  proto::QhHilStateIn f = {7, 100, -200, 300, 1, 2, 3, 1000, -1000, -500, 10, 20, 30};
  return f;
}

fc::Stabilizer stabilizer(proto::Source source) {
  fc::Config c;
  fc::config_defaults(c);
  c.sys.source = static_cast<uint8_t>(source);
  fc::Stabilizer s;
  s.begin(c, proto::ConfigStatus::loaded, true);
  return s;
}

}  // namespace

TEST_CASE("a valid frame is copied field for field") {
  State s = {};
  REQUIRE(fc::hil_decode(frame(), s));
  const State want = {100, -200, 300, 1, 2, 3, 1000, -1000, -500, 10, 20, 30};
  CHECK(memcmp(&s, &want, sizeof s) == 0);
}

TEST_CASE("Euler ranges: roll, yaw within pi, pitch within pi/2") {
  State s = {};
  proto::QhHilStateIn f = frame();
  f.roll = fc::kPiLsb;
  f.yaw = -fc::kPiLsb;
  f.pitch = fc::kHalfPiLsb;
  CHECK(fc::hil_decode(f, s));
  const State before = s;
  for (int field = 0; field < 3; ++field) {
    proto::QhHilStateIn bad = frame();
    if (field == 0) bad.roll = fc::kPiLsb + 1;
    if (field == 1) bad.pitch = -fc::kHalfPiLsb - 1;
    if (field == 2) bad.yaw = -fc::kPiLsb - 1;
    CHECK_FALSE(fc::hil_decode(bad, s));
    CHECK(memcmp(&s, &before, sizeof s) == 0);  // nothing changed
  }
}

TEST_CASE("INT16_MIN is refused in every other field") {
  for (int i = 0; i < 9; ++i) {
    proto::QhHilStateIn f = frame();
    int16_t v = INT16_MIN;
    memcpy(reinterpret_cast<uint8_t*>(&f) + 1 + 2 * (3 + i), &v, 2);
    State s = {};
    CHECK_FALSE(fc::hil_decode(f, s));
    f = frame();
    v = INT16_MAX;
    memcpy(reinterpret_cast<uint8_t*>(&f) + 1 + 2 * (3 + i), &v, 2);
    CHECK(fc::hil_decode(f, s));
  }
}

TEST_CASE("the stabilizer counts accepted and rejected frames and keeps its state on reject") {
  fc::Stabilizer fc = stabilizer(proto::Source::hil);
  CHECK(fc.hil_state(frame(), 10));
  CHECK(fc.due());
  CHECK(fc.counters.hil_frames == 1);
  CHECK(fc.counters.last_seq == 7);
  CHECK(fc.state().z == -500);
  fc.run();
  proto::QhHilStateIn bad = frame();
  bad.seq = 8;
  bad.z = 1;
  bad.pitch = 20000;
  CHECK_FALSE(fc.hil_state(bad, 20));
  CHECK_FALSE(fc.due());
  CHECK(fc.counters.rx_bad_value == 1);
  CHECK(fc.counters.hil_frames == 1);
  CHECK(fc.counters.last_seq == 7);
  CHECK(fc.state().z == -500);
}

TEST_CASE("mocap: the frame supplies yaw, position, velocity; the IMU the rest") {
  fc::Stabilizer fc = stabilizer(proto::Source::mocap);
  State imu = {};
  imu.roll = 11, imu.pitch = 12, imu.yaw = 13, imu.p = 14, imu.q = 15, imu.r = 16;
  fc.onboard_state(imu, 10);
  CHECK(fc.due());
  fc.run();
  CHECK(fc.hil_state(frame(), 10));
  CHECK_FALSE(fc.due());  // mocap runs the control law at the IMU rate
  const State want = {11, 12, 300, 14, 15, 16, 1000, -1000, -500, 10, 20, 30};
  CHECK(memcmp(&fc.state(), &want, sizeof want) == 0);
}

TEST_CASE("onboard: frames are counted, not used; the IMU supplies the attitude") {
  fc::Stabilizer fc = stabilizer(proto::Source::onboard);
  CHECK(fc.hil_state(frame(), 10));
  CHECK(fc.counters.hil_frames == 1);
  CHECK(fc.state().z == 0);
  CHECK_FALSE(fc.due());
  State imu = {};
  imu.yaw = 99;
  fc.onboard_state(imu, 10);
  CHECK(fc.state().yaw == 99);
  CHECK(fc.due());
}
