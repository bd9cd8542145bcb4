// The waypoint table: validation, playing (step / linear, yaw wrap, before the first point, the
// end), the stabilizer's trajectory setpoint source, the MSP messages, and the EEPROM image.
#include <doctest.h>
#include <string.h>

#include <vector>

#include "config.h"
#include "fastmath.h"
#include "msp_handler.h"
#include "stabilizer_fixture.h"
#include "trajectory.h"

using namespace proto;
using fc::Waypoint;

namespace {

constexpr uint8_t kStep = static_cast<uint8_t>(Interp::step);
constexpr uint8_t kLinear = static_cast<uint8_t>(Interp::linear);

fc::TrajectoryTable table(std::initializer_list<Waypoint> pts) {
  fc::TrajectoryTable t = {};
  for (const Waypoint& p : pts) t.point[t.count++] = p;
  return t;
}

fc::Setpoint hold() {
  fc::Setpoint sp = {Mode::position, 11, 22, 33, 44, 0, 0, 0};
  return sp;
}

// The setpoint the table gives at t ms after a start at 1000 ms.
fc::Setpoint at(fc::Trajectory& tr, const fc::TrajectoryTable& t, uint32_t ms) {
  fc::Setpoint sp = hold();
  tr.at(t, 1000 + ms, sp);
  return sp;
}

struct FakeBoard : fc::Board {
  int saves = 0;
  std::vector<uint8_t> eeprom = std::vector<uint8_t>(fc::kConfigEepromSize, 0xFF);
  fc::ImageSlot slot;
  void raw_imu(RawImuOut& out) override { memset(&out, 0, sizeof out); }
  uint16_t i2c_errors() override { return 0; }
  uint16_t stack_free() override { return 1000; }
  uint8_t reset_cause() override { return 1; }
  uint32_t build_hash() override { return 0; }
  uint8_t vbat() override { return 0; }
  void save_config(const fc::Config& c) override {
    ++saves;
    fc::config_save(
        c, [this](uint16_t i, uint8_t b) { eeprom[i] = b; }, slot);
  }
  void save_lock(bool, uint32_t) override {}
};

struct Bench {
  FakeBoard board;
  fc::Stabilizer fc;
  fc::MspHandler msp{fc, board};
  uint32_t now = 1000;

  explicit Bench(SetpointSource src = SetpointSource::trajectory) {
    fc::Config c;
    fc::config_defaults(c);
    c.sys.setpoint_source = static_cast<uint8_t>(src);
    fc.begin(c, ConfigStatus::loaded, false);
  }

  // One request; returns the reply's direction ('>' or '!') and fills payload.
  template <class T = uint8_t>
  char ask(uint8_t cmd, const void* in, uint8_t size, T* payload = nullptr) {
    uint8_t out[fc::kMspFrameMax];
    const uint8_t n = msp.handle(cmd, static_cast<const uint8_t*>(in), size, now, out);
    REQUIRE(n >= 6);
    if (payload && out[2] == '>') {
      REQUIRE(out[3] == sizeof(T));
      memcpy(payload, out + 5, sizeof(T));
    }
    return static_cast<char>(out[2]);
  }
  char set(uint8_t i, uint16_t t, int16_t x, int16_t y, int16_t z, int16_t yaw, uint8_t interp) {
    const QhTrajSetPointIn in = {i, t, x, y, z, yaw, interp};
    return ask(kMspQhTrajSetPoint, &in, sizeof in);
  }
  char cmd(TrajCmd c, QhTrajCmdOut* status = nullptr) {
    const QhTrajCmdIn in = {static_cast<uint8_t>(c)};
    return ask(kMspQhTrajCmd, &in, sizeof in, status);
  }
  void hil() {
    const QhHilStateIn s = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    fc.hil_state(s, now);
  }
  // Advances to t ms with HIL frames every 8 ms and a control run after each.
  void fly_to(uint32_t t) {
    for (; now < t; ++now) {
      if (now % 8 == 0) hil();
      fc.tick(now);
      if (fc.due()) fc.run();
    }
  }
};

}  // namespace

TEST_CASE("waypoint and table validity; runnable = times strictly increasing") {
  CHECK(fc::waypoint_valid(Waypoint{0, 0, 0, 0, 0, kStep}));
  CHECK(
      fc::waypoint_valid(Waypoint{1, -32767, 32767, 5, static_cast<int16_t>(fc::kPiLsb), kLinear}));
  CHECK_FALSE(
      fc::waypoint_valid(Waypoint{0, 0, 0, 0, static_cast<int16_t>(fc::kPiLsb + 1), kStep}));
  CHECK_FALSE(fc::waypoint_valid(Waypoint{0, INT16_MIN, 0, 0, 0, kStep}));
  CHECK_FALSE(fc::waypoint_valid(Waypoint{0, 0, 0, 0, 0, 2}));
  CHECK_FALSE(fc::table_runnable(table({})));
  CHECK(fc::table_runnable(table({{0, 0, 0, 0, 0, kStep}})));
  CHECK(fc::table_runnable(table({{0, 0, 0, 0, 0, kStep}, {100, 0, 0, 0, 0, kStep}})));
  CHECK_FALSE(fc::table_runnable(table({{100, 0, 0, 0, 0, kStep}, {100, 0, 0, 0, 0, kStep}})));
  CHECK_FALSE(fc::table_runnable(table({{200, 0, 0, 0, 0, kStep}, {100, 0, 0, 0, 0, kStep}})));
  fc::TrajectoryTable t = {};
  t.count = kTrajectoryPoints + 1;
  CHECK_FALSE(fc::table_valid(t));
}

TEST_CASE("step points hold until the next point's time; the last point is held at the end") {
  const fc::TrajectoryTable t = table({{0, 100, 200, -1000, 0, kStep},
                                       {150, 300, 400, -1250, 5000, kStep},
                                       {400, 0, 0, -500, -5000, kStep}});
  fc::Trajectory tr;
  REQUIRE(tr.start(t, 1000));
  CHECK(tr.running());
  fc::Setpoint sp = at(tr, t, 0);
  CHECK(sp.z == -1000);
  CHECK(sp.x == 100);
  CHECK(sp.mode == Mode::position);  // the table leaves the mode, roll and pitch alone
  CHECK(at(tr, t, 1499).z == -1000);
  sp = at(tr, t, 1500);
  CHECK(sp.z == -1250);
  CHECK(sp.yaw == 5000);
  CHECK(tr.segment() == 1);
  CHECK(at(tr, t, 3999).z == -1250);
  CHECK_FALSE(tr.past_end(1000 + 3999));
  CHECK(tr.past_end(1000 + 4000));
  sp = at(tr, t, 4000);
  CHECK(sp.z == -500);
  CHECK(sp.yaw == -5000);
  CHECK(tr.state() == TrajState::finished);
  CHECK_FALSE(tr.running());
  CHECK(at(tr, t, 100000).z == -500);
  CHECK(tr.elapsed(1000 + 4000) == 400);
}

TEST_CASE("linear points ramp to the next point") {
  const fc::TrajectoryTable t = table({{0, 0, 0, 0, 0, kLinear},
                                       {200, 1000, -2000, -1250, 0, kLinear},
                                       {300, 1000, -2000, -1250, 0, kStep}});
  fc::Trajectory tr;
  REQUIRE(tr.start(t, 1000));
  fc::Setpoint sp = at(tr, t, 500);  // a quarter of the first segment
  CHECK(sp.x == 250);
  CHECK(sp.y == -500);
  CHECK(sp.z == doctest::Approx(-312.5).epsilon(0.005));
  sp = at(tr, t, 1000);
  CHECK(sp.x == 500);
  CHECK(sp.z == doctest::Approx(-625).epsilon(0.002));
  sp = at(tr, t, 1999);
  CHECK(sp.x == doctest::Approx(999.5).epsilon(0.001));
  CHECK(at(tr, t, 2000).x == 1000);
  CHECK(at(tr, t, 2500).z == -1250);
}

TEST_CASE("linear yaw turns the short way across +-pi; full-range ramps do not overflow") {
  const int16_t a = static_cast<int16_t>(fc::kPiLsb - 1000),
                b = static_cast<int16_t>(-fc::kPiLsb + 1000);
  const fc::TrajectoryTable t =
      table({{0, -32767, 32767, 0, a, kLinear}, {100, 32767, -32767, 0, b, kLinear}});
  fc::Trajectory tr;
  REQUIRE(tr.start(t, 1000));
  fc::Setpoint sp = at(tr, t, 250);  // a quarter: 500 LSB past a, still below pi
  CHECK(sp.yaw == a + 500);
  sp = at(tr, t, 750);  // three quarters: across pi, 500 LSB short of b
  CHECK(sp.yaw == b - 500);
  CHECK(sp.x == doctest::Approx(16383).epsilon(0.001));
  CHECK(sp.y == doctest::Approx(-16383).epsilon(0.001));
}

TEST_CASE("before the first point's time the setpoint is left alone; long segments") {
  const fc::TrajectoryTable t =
      table({{300, 100, 0, -1000, 0, kLinear}, {60000, 200, 0, -2000, 0, kStep}});  // 597 s ramp
  fc::Trajectory tr;
  REQUIRE(tr.start(t, 1000));
  fc::Setpoint sp = at(tr, t, 2999);
  CHECK(sp.x == 11);
  CHECK(sp.z == 33);
  CHECK(sp.yaw == 44);
  CHECK(at(tr, t, 3000).x == 100);
  sp = at(tr, t, 3000 + 298500);  // half way
  CHECK(sp.x == doctest::Approx(150).epsilon(0.01));
  CHECK(sp.z == doctest::Approx(-1500).epsilon(0.001));
  CHECK(at(tr, t, 600000 - 1).z == doctest::Approx(-2000).epsilon(0.001));
}

TEST_CASE("start refuses an empty or unordered table; stop") {
  fc::Trajectory tr;
  CHECK_FALSE(tr.start(table({}), 0));
  CHECK(tr.state() == TrajState::idle);
  const fc::TrajectoryTable t = table({{0, 1, 2, 3, 4, kStep}});
  REQUIRE(tr.start(t, 0));
  tr.stop();
  CHECK(tr.state() == TrajState::idle);
  CHECK(tr.elapsed(5000) == 0);
}

TEST_CASE("MSP: points are written in order, read back, refused when out of range") {
  Bench b;
  CHECK(b.set(1, 0, 0, 0, 0, 0, kStep) == '!');  // past the count
  CHECK(b.set(0, 0, 10, 20, -1000, 0, kStep) == '>');
  CHECK(b.set(1, 200, 30, 40, -1500, 3000, kLinear) == '>');
  CHECK(b.set(1, 250, 30, 40, -1500, 3000, kLinear) == '>');  // replace
  CHECK(b.set(2, 300, 0, 0, 0, 32000, kStep) == '!');         // yaw > pi
  CHECK(b.set(2, 300, 0, 0, 0, 0, 7) == '!');                 // interp
  CHECK(b.set(kTrajectoryPoints, 0, 0, 0, 0, 0, kStep) == '!');
  CHECK(b.fc.counters.rx_bad_value == 4);
  const QhTrajPointIn q = {1};
  QhTrajPointOut p;
  REQUIRE(b.ask(kMspQhTrajPoint, &q, sizeof q, &p) == '>');
  CHECK(+p.index == 1);
  CHECK(+p.count == 2);
  CHECK(+p.t == 250);
  CHECK(+p.z == -1500);
  CHECK(+p.yaw == 3000);
  CHECK(+p.interp == kLinear);
  const QhTrajPointIn beyond = {2};
  CHECK(b.ask(kMspQhTrajPoint, &beyond, sizeof beyond) == '!');
  // A full table: 16 points, the 17th refused.
  for (uint8_t i = 2; i < kTrajectoryPoints; ++i) {
    CHECK(b.set(i, static_cast<uint16_t>(300 + 10 * i), 0, 0, 0, 0, kStep) == '>');
  }
  CHECK(b.set(kTrajectoryPoints, 999, 0, 0, 0, 0, kStep) == '!');
  QhTrajCmdOut st;
  REQUIRE(b.cmd(TrajCmd::status, &st) == '>');
  CHECK(+st.count == kTrajectoryPoints);
  CHECK(+st.state == static_cast<uint8_t>(TrajState::idle));
  REQUIRE(b.cmd(TrajCmd::clear, &st) == '>');
  CHECK(+st.count == 0);
  const QhTrajCmdIn bad = {9};
  CHECK(b.ask(kMspQhTrajCmd, &bad, sizeof bad) == '!');
}

TEST_CASE("MSP start: trajectory setpoint source and a runnable table only") {
  Bench host(SetpointSource::host);
  host.set(0, 0, 0, 0, -1000, 0, kStep);
  CHECK(host.cmd(TrajCmd::start) == '!');
  Bench b;
  CHECK(b.cmd(TrajCmd::start) == '!');  // empty
  b.set(0, 100, 0, 0, -1000, 0, kStep);
  b.set(1, 100, 0, 0, -1000, 0, kStep);
  CHECK(b.cmd(TrajCmd::start) == '!');  // times not increasing
  b.set(1, 200, 0, 0, -1000, 0, kStep);
  QhTrajCmdOut st;
  CHECK(b.cmd(TrajCmd::start, &st) == '>');
  CHECK(+st.state == static_cast<uint8_t>(TrajState::running));
  CHECK(b.set(0, 0, 0, 0, 0, 0, kStep) == '!');  // not while it plays
  const uint8_t bit = 1 << static_cast<uint8_t>(Flags::trajectory);
  CHECK((b.fc.flags(b.now) & bit) != 0);
}

TEST_CASE("the stabilizer's setpoint follows the table in time; stop and the end hold a point") {
  Bench b;
  const QhSetpointIn sp = {0, 0, 0, -500, 0, 0, 0};  // attitude mode: the table drives z, yaw
  uint8_t out[fc::kMspFrameMax];
  b.msp.handle(kMspQhSetpoint, reinterpret_cast<const uint8_t*>(&sp), sizeof sp, b.now, out);
  b.set(0, 100, 0, 0, -1000, 0, kStep);      // at 1 s: 1 m up
  b.set(1, 200, 0, 0, -1000, 0, kLinear);    // at 2 s: ramp ...
  b.set(2, 400, 0, 0, -2000, 10000, kStep);  // ... to 2 m, yaw 1 rad at 4 s
  b.fly_to(1000);
  REQUIRE(b.cmd(TrajCmd::start) == '>');
  const uint32_t t0 = b.now;
  b.fly_to(t0 + 990);
  CHECK(b.fc.controller().target().z == -500);  // before the first point: QH_SETPOINT
  b.fly_to(t0 + 1010);
  CHECK(b.fc.controller().target().z == -1000);
  b.fly_to(t0 + 3010);  // half way up the ramp (the last run was at most 8 ms ago)
  CHECK(b.fc.controller().target().z == doctest::Approx(-1500).epsilon(0.005));
  CHECK(b.fc.controller().target().yaw == doctest::Approx(5000).epsilon(0.01));
  QhTrajCmdOut st;
  b.cmd(TrajCmd::status, &st);
  CHECK(+st.segment == 1);
  CHECK(+st.elapsed == doctest::Approx(301).epsilon(0.01));
  b.fly_to(t0 + 4020);
  CHECK(b.fc.controller().target().z == -2000);
  CHECK(b.fc.controller().target().yaw == 10000);
  CHECK_FALSE(b.fc.trajectory().running());
  b.cmd(TrajCmd::status, &st);
  CHECK(+st.state == static_cast<uint8_t>(TrajState::finished));
  CHECK(b.fc.setpoint().z == -2000);  // the QH_SETPOINT now holds the last point
  b.fly_to(t0 + 5000);
  CHECK(b.fc.controller().target().z == -2000);
  // Restart and stop half way: the point where it stopped is held.
  REQUIRE(b.cmd(TrajCmd::start) == '>');
  const uint32_t t1 = b.now;
  b.fly_to(t1 + 2500);
  REQUIRE(b.cmd(TrajCmd::stop, &st) == '>');
  CHECK(+st.state == static_cast<uint8_t>(TrajState::idle));
  b.fly_to(t1 + 4500);
  CHECK(b.fc.controller().target().z == doctest::Approx(-1250).epsilon(0.01));
  CHECK(b.fc.setpoint().z == doctest::Approx(-1250).epsilon(0.01));
}

TEST_CASE("a disarm (or failsafe) stops the table; AUX3 starts and stops it") {
  Bench b;
  b.set(0, 0, 0, 0, -1000, 0, kStep);
  b.set(1, 1000, 0, 0, -2000, 0, kStep);
  b.fly_to(1100);
  REQUIRE(b.fc.arm(b.now));
  REQUIRE(b.fc.traj_start(b.now));
  b.fly_to(1200);
  b.fc.disarm();
  CHECK_FALSE(b.fc.trajectory().running());
  CHECK(b.fc.setpoint().z == -1000);
  // AUX3 through SET_RAW_RC.
  SetRawRcIn rc = {{1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000}};
  rc_override(b.fc, rc, b.now);
  rc.channel[kRcAux3] = 2000;
  rc_override(b.fc, rc, b.now + 20);
  CHECK(b.fc.trajectory().running());
  rc.channel[kRcAux3] = 1000;
  rc_override(b.fc, rc, b.now + 40);
  CHECK_FALSE(b.fc.trajectory().running());
}

TEST_CASE("save: the table goes to EEPROM with the config (not while armed); a reboot loads it") {
  Bench b;
  b.set(0, 0, 1, 2, -1000, 0, kStep);
  b.set(1, 500, 3, 4, -2000, -20000, kLinear);
  CHECK(b.cmd(TrajCmd::save) == '>');
  CHECK(b.board.saves == 1);
  fc::Config back;
  fc::ImageSlot slot;
  CHECK(fc::config_load(
            back, [&](uint16_t i) { return b.board.eeprom[i]; }, slot) == ConfigStatus::loaded);
  CHECK(back.trajectory.count == 2);
  CHECK(+back.trajectory.point[1].t == 500);
  CHECK(+back.trajectory.point[1].yaw == -20000);
  CHECK(back.trajectory.point[1].interp == kLinear);
  CHECK(back.sys.setpoint_source == static_cast<uint8_t>(SetpointSource::trajectory));
  // The rebooted board plays it.
  fc::Stabilizer rebooted;
  rebooted.begin(back, ConfigStatus::loaded, false);
  CHECK(rebooted.traj_start(0));
  // Armed: refused.
  b.fly_to(1100);
  REQUIRE(b.fc.arm(b.now));
  CHECK(b.cmd(TrajCmd::save) == '!');
  CHECK(b.board.saves == 1);
}

TEST_CASE("EEPROM image: layout version 4; a version-1 or -2 image or a bad table loads defaults") {
  fc::Config c;
  fc::config_defaults(c);
  CHECK(c.trajectory.count == 0);
  c.trajectory.count = 1;
  c.trajectory.point[0] = Waypoint{7, 1, 2, 3, 4, kLinear};
  std::vector<uint8_t> image(fc::kConfigImageSize);
  fc::config_serialize(c, image.data());
  CHECK(image[0] == 4);
  CHECK(fc::kConfigVersion == 4);
  // + the MultiWii settings: box 4, acc zero 6, trim 4, MISC 10, PID 15, RC tuning 7, servos 56
  CHECK(fc::kConfigImageSize == 7 + 13 + 6 * 20 + 1 + 11 * kTrajectoryPoints + 102);
  fc::Config out;
  REQUIRE(fc::config_deserialize(image.data(), out) == ConfigStatus::loaded);
  CHECK(+out.trajectory.point[0].t == 7);
  // A layout-1 image (what the previous firmware wrote: version 1, 12-byte sys, gains).
  std::vector<uint8_t> v1(1 + 12 + 6 * 20 + 1, 0);
  v1[0] = 1;
  std::vector<uint8_t> padded(fc::kConfigImageSize, 0);
  memcpy(padded.data(), v1.data(), v1.size());
  CHECK(fc::config_deserialize(padded.data(), out) == ConfigStatus::defaults_old_layout);
  CHECK(out.trajectory.count == 0);
  padded[0] = 2;  // layout 2: no MultiWii settings
  CHECK(fc::config_deserialize(padded.data(), out) == ConfigStatus::defaults_old_layout);
  // A consistent image whose table is invalid.
  c.trajectory.count = kTrajectoryPoints + 3;
  fc::config_serialize(c, image.data());
  CHECK(fc::config_deserialize(image.data(), out) == ConfigStatus::defaults_bad_checksum);
  CHECK(out.trajectory.count == 0);
}
