// Per-state source selection (config source: hil / mocap / onboard), the IMU failsafe, source
// and setpoint-source switches, and how they show in QH_CONFIG and QH_TELEMETRY.
#include <doctest.h>
#include <string.h>

#include "config.h"
#include "msp_handler.h"
#include "stabilizer.h"
#include "stabilizer_fixture.h"

using namespace proto;
using fc::State;

namespace {

QhHilStateIn hil(int16_t roll, int16_t yaw, int16_t x, int16_t z) {
  QhHilStateIn f = {1, roll, 0, yaw, 100, 200, 300, x, 0, z, 10, 20, 30};
  return f;
}

State imu(int16_t roll, int16_t yaw) {
  State s = {};
  s.roll = roll, s.yaw = yaw, s.p = 7, s.q = 8, s.r = 9;
  return s;
}

struct NoBoard : fc::Board {
  void raw_imu(RawImuOut& out) override { memset(&out, 0, sizeof out); }
  uint16_t i2c_errors() override { return 0; }
  uint16_t stack_free() override { return 0; }
  uint8_t reset_cause() override { return 0; }
  uint32_t build_hash() override { return 0; }
  uint8_t vbat() override { return 0; }
  void save_config(const fc::Config&) override {}
  void save_lock(bool, uint32_t) override {}
};

}  // namespace

TEST_CASE("hil: every state from the HIL frame; the IMU estimate is ignored") {
  fc::Stabilizer st = make_stabilizer(Source::hil);
  st.onboard_state(imu(555, 666), 0);
  CHECK_FALSE(st.due());
  CHECK(st.hil_state(hil(100, 200, 300, -400), 0));
  CHECK(st.due());
  CHECK(st.state().roll == 100);
  CHECK(st.state().yaw == 200);
  CHECK(st.state().p == 100);
  CHECK(st.state().z == -400);
  CHECK(st.arm(0));
}

TEST_CASE("mocap: roll, pitch, rates from the IMU; yaw, position, velocity from the frame") {
  fc::Stabilizer st = make_stabilizer(Source::mocap);
  st.hil_state(hil(100, 200, 300, -400), 0);
  CHECK_FALSE(st.due());   // the control law runs on IMU samples
  CHECK_FALSE(st.arm(0));  // no IMU sample yet
  st.onboard_state(imu(555, 666), 4);
  CHECK(st.due());
  CHECK(st.state().roll == 555);
  CHECK(st.state().p == 7);
  CHECK(st.state().r == 9);
  CHECK(st.state().yaw == 200);
  CHECK(st.state().x == 300);
  CHECK(st.state().vz == 30);
  CHECK(st.arm(4));
}

TEST_CASE("mocap: both inputs are watched; either silent trips the failsafe") {
  for (int which = 0; which < 2; ++which) {
    fc::Stabilizer st = make_stabilizer(Source::mocap);
    uint32_t t = 0;
    st.hil_state(hil(0, 0, 0, 0), t);
    st.onboard_state(imu(0, 0), t);
    REQUIRE(st.arm(t));
    for (; t < 400; ++t) {
      if (which != 0 && t % 8 == 0) st.hil_state(hil(0, 0, 0, 0), t);
      if (which != 1 && t % 4 == 0) st.onboard_state(imu(0, 0), t);
      st.tick(t);
      if (!st.armed()) break;
    }
    CHECK_FALSE(st.armed());
    CHECK(st.counters.failsafe_count == 1);
    // mocap stream lost: after failsafe_ms; IMU lost: after imu_timeout_ms
    CHECK(t == (which == 0 ? kFailsafeMs + 1 : kImuTimeoutMs + 1));
  }
}

TEST_CASE("onboard: all of the attitude from the IMU; frames counted, not used; IMU failsafe") {
  fc::Stabilizer st = make_stabilizer(Source::onboard);
  CHECK_FALSE(st.arm(0));
  st.hil_state(hil(100, 200, 300, -400), 0);
  CHECK(st.counters.hil_frames == 1);
  CHECK(st.state().x == 0);
  CHECK(st.state().z == 0);
  st.onboard_state(imu(555, 666), 0);
  CHECK(st.state().yaw == 666);
  REQUIRE(st.arm(0));
  for (uint32_t t = 1; t <= 500; ++t) st.tick(t);  // no HIL stream needed...
  CHECK_FALSE(st.armed());                         // ...but the IMU went silent
  CHECK(st.counters.failsafe_count == 1);
  // Without an IMU at all nothing arms.
  fc::Stabilizer blind = make_stabilizer(Source::onboard, SetpointSource::host, false);
  blind.onboard_state(imu(0, 0), 0);
  CHECK_FALSE(blind.arm(0));
}

TEST_CASE("onboard: position setpoints fly level in attitude mode on hover_us (no altitude)") {
  fc::Stabilizer st = make_stabilizer(Source::onboard);
  const QhSetpointIn sp = {1, 2000, 0, -1500, 0, 0, 0};
  REQUIRE(st.set_setpoint(sp));
  CHECK(st.mode() == Mode::attitude);
  st.onboard_state(imu(0, 0), 0);
  REQUIRE(st.arm(0));
  st.onboard_state(imu(0, 0), 4);
  st.run();
  CHECK(st.controller().target().pitch == 0);
  CHECK(st.controller().target().roll == 0);
  CHECK(st.control().uz == static_cast<int16_t>(kHoverUs));
  CHECK(st.controller().pid(kLoopAlt).integrator() == 0.0f);
  const uint8_t position_bit = 1 << static_cast<uint8_t>(Flags::position_mode);
  CHECK((st.flags(0) & position_bit) == 0);
}

TEST_CASE("onboard with a barometer: the altitude loop holds its estimate's z") {
  fc::Stabilizer st = make_stabilizer(Source::onboard);
  st.set_baro_present(true);
  const QhSetpointIn sp = {1, 2000, 0, -1500, 0, 0, 0};
  REQUIRE(st.set_setpoint(sp));
  st.onboard_state(imu(0, 0), 0);
  REQUIRE(st.arm(0));
  st.onboard_state(imu(0, 0), 4);
  st.onboard_altitude(-1000, 0);  // 1 m up, 0.5 m below the setpoint
  st.run();
  CHECK(st.state().z == -1000);
  CHECK(st.controller().target().pitch == 0);               // still no position: level
  CHECK(st.control().uz > static_cast<int16_t>(kHoverUs));  // climbs towards -1.5 m
  st.onboard_altitude(-2000, 0);
  st.onboard_state(imu(0, 0), 8);
  st.run();
  CHECK(st.control().uz < static_cast<int16_t>(kHoverUs));

  fc::Stabilizer mocap = make_stabilizer(Source::mocap);  // mocap's z is the HIL frame's
  mocap.set_baro_present(true);
  mocap.onboard_altitude(-1000, 0);
  CHECK(mocap.state().z == 0);
}

TEST_CASE("switching the source drops what the old one measured") {
  fc::Stabilizer st = make_stabilizer(Source::hil);
  st.hil_state(hil(100, 200, 300, -400), 0);
  CHECK(st.arm(0));
  st.disarm();
  QhConfigOut c = st.config().sys;
  c.source = static_cast<uint8_t>(Source::onboard);
  REQUIRE(st.set_sys(c));
  CHECK(st.state().z == 0);
  CHECK(st.state().roll == 0);
  CHECK_FALSE(st.due());
  CHECK_FALSE(st.arm(1));  // a fresh IMU sample is needed
  c.source = static_cast<uint8_t>(Source::mocap);
  REQUIRE(st.set_sys(c));
  st.onboard_state(imu(0, 0), 2);
  CHECK_FALSE(st.arm(2));  // and a fresh mocap frame
  st.hil_state(hil(0, 0, 0, 0), 2);
  CHECK(st.arm(2));
}

TEST_CASE("QH_CONFIG / QH_SET_CONFIG carry setpoint_source; QH_TELEMETRY reports both sources") {
  fc::Stabilizer st = make_stabilizer(Source::hil);
  NoBoard board;
  fc::MspHandler msp(st, board);
  uint8_t out[fc::kMspFrameMax];
  REQUIRE(msp.handle(kMspQhConfig, nullptr, 0, 0, out) == 6 + sizeof(QhConfigOut));
  QhConfigOut c;
  memcpy(&c, out + 5, sizeof c);
  CHECK(+c.setpoint_source == static_cast<uint8_t>(SetpointSource::host));
  c.setpoint_source = static_cast<uint8_t>(SetpointSource::trajectory);
  c.source = static_cast<uint8_t>(Source::mocap);
  msp.handle(kMspQhSetConfig, reinterpret_cast<const uint8_t*>(&c), sizeof c, 0, out);
  CHECK(out[2] == '>');
  CHECK(st.setpoint_source() == SetpointSource::trajectory);
  c.setpoint_source = 3;
  msp.handle(kMspQhSetConfig, reinterpret_cast<const uint8_t*>(&c), sizeof c, 0, out);
  CHECK(out[2] == '!');
  REQUIRE(msp.handle(kMspQhTelemetry, nullptr, 0, 0, out) == 6 + sizeof(QhTelemetryOut));
  QhTelemetryOut t;
  memcpy(&t, out + 5, sizeof t);
  CHECK(+t.source == static_cast<uint8_t>(Source::mocap));
  CHECK(+t.setpoint_source == static_cast<uint8_t>(SetpointSource::trajectory));
  CHECK(+t.rc_frames == 0);
  CHECK(+t.rc_bad_frames == 0);
}
