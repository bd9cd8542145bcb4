// MSP dispatch end to end: bytes in through a port's parser, reply frames out, against a fake
// board. Covers every id, the refusals and counters, arming and the failsafe. Packed reply
// fields are read as +r.field: doctest binds its operands by reference.
#include <doctest.h>
#include <math.h>
#include <string.h>

#include <initializer_list>
#include <string>
#include <vector>

#include "config.h"
#include "fastmath.h"
#include "msp_handler.h"

using namespace proto;
using Bytes = std::vector<uint8_t>;

namespace {

struct FakeBoard : fc::Board {
  int saves = 0;
  fc::Config saved = {};
  void raw_imu(RawImuOut& out) override {
    const RawImuOut r = {{1, 2, 512}, {4, 5, 6}, {0, 0, 0}};
    out = r;
  }
  uint16_t i2c_errors() override { return 3; }
  uint16_t stack_free() override { return 4321; }
  uint8_t reset_cause() override { return 0x08; }
  uint32_t build_hash() override { return 0x1234abcdUL; }
  uint8_t vbat() override { return 111; }
  void save_config(const fc::Config& c) override {
    ++saves;
    saved = c;
  }
  int lock_saves = 0;
  bool lock_saved = false;
  uint32_t key_saved = 0;
  void save_lock(bool locked, uint32_t key) override {
    ++lock_saves;
    lock_saved = locked;
    key_saved = key;
  }
};

struct Reply {
  char dir = 0;
  uint8_t cmd = 0;
  Bytes payload;
  bool none = true;  // no frame at all
};

struct Bench {
  FakeBoard board;
  fc::Stabilizer fc;
  fc::MspHandler msp{fc, board};
  fc::MspParser port;
  uint32_t now = 1000;

  Bench() {
    fc::Config c;
    fc::config_defaults(c);
    fc.begin(c, ConfigStatus::loaded, false);
  }

  // Sends raw bytes; returns the one reply they produce (checked for framing).
  Reply raw(const Bytes& bytes) {
    Reply r;
    for (uint8_t b : bytes) {
      uint8_t out[fc::kMspFrameMax];
      const uint8_t n = msp.feed(port, b, now, out);
      if (!n) continue;
      REQUIRE(r.none);  // at most one reply per request
      REQUIRE(n >= 6);
      REQUIRE(out[0] == '$');
      REQUIRE(out[1] == 'M');
      REQUIRE(n == out[3] + 6);
      uint8_t crc = 0;
      for (uint8_t i = 3; i < n - 1; ++i) crc ^= out[i];
      REQUIRE(crc == out[n - 1]);
      r.none = false;
      r.dir = static_cast<char>(out[2]);
      r.cmd = out[4];
      r.payload.assign(out + 5, out + n - 1);
    }
    return r;
  }

  Reply send(uint8_t cmd, const void* payload = nullptr, uint8_t size = 0) {
    Bytes f(fc::kMspFrameMax);
    f.resize(fc::msp_encode(f.data(), '<', cmd, payload, size));
    return raw(f);
  }

  template <class T>
  Reply send_struct(uint8_t cmd, const T& in) {
    return send(cmd, &in, sizeof in);
  }

  Reply hil(int16_t z = 0, uint8_t seq = 1) {
    const QhHilStateIn s = {seq, 0, 0, 0, 0, 0, 0, 0, 0, z, 0, 0, 0};
    return send_struct(kMspQhHilState, s);
  }

  Reply arm(uint8_t on) { return send_struct(kMspQhArm, QhArmIn{on}); }
};

template <class T>
T as(const Reply& r) {
  REQUIRE(r.dir == '>');
  REQUIRE(r.payload.size() == sizeof(T));
  T v;
  memcpy(&v, r.payload.data(), sizeof v);
  return v;
}

bool refused(const Reply& r, uint8_t cmd) {
  return !r.none && r.dir == '!' && r.cmd == cmd && r.payload.empty();
}

bool acked(const Reply& r, uint8_t cmd) {
  return !r.none && r.dir == '>' && r.cmd == cmd && r.payload.empty();
}

QhSetGainsIn set_gains(uint8_t loop, float kp, float ki, float kd, float il, float ol) {
  QhSetGainsIn g;
  g.loop = loop, g.kp = kp, g.ki = ki, g.kd = kd, g.i_limit = il, g.out_limit = ol;
  return g;
}

}  // namespace

TEST_CASE("IDENT: MultiWii 2.4, QUADP") {
  Bench b;
  const IdentOut r = as<IdentOut>(b.send(kMspIdent));
  CHECK(+r.version == 240);
  CHECK(+r.multitype == 2);
  CHECK(+r.msp_version == 0);
}

TEST_CASE("unknown ids get an error frame; no counter moves") {
  Bench b;
  CHECK(refused(b.send(99), 99));
  CHECK(refused(b.send(214), 214));
  CHECK(b.fc.counters.rx_bad_size == 0);
  CHECK(b.fc.counters.rx_bad_value == 0);
}

TEST_CASE("wrong sizes are counted and refused; silent ids stay silent") {
  Bench b;
  const uint8_t one = 1;
  CHECK(refused(b.send(kMspIdent, &one, 1), kMspIdent));
  CHECK(refused(b.send(kMspQhArm), kMspQhArm));
  CHECK(b.send(kMspQhHilState, &one, 1).none);
  CHECK(b.send(kMspSetRawRc, &one, 1).none);
  CHECK(b.fc.counters.rx_bad_size == 4);
  CHECK(b.fc.counters.hil_frames == 0);
}

TEST_CASE("bad checksums and oversize frames are counted; the next frame is handled") {
  Bench b;
  Bytes f(fc::kMspFrameMax);
  const QhHilStateIn s = {3, 0, 0, 0, 0, 0, 0, 0, 0, 5, 0, 0, 0};
  f.resize(fc::msp_encode(f.data(), '<', kMspQhHilState, &s, sizeof s));
  f.back() ^= 1;
  CHECK(b.raw(f).none);
  CHECK(b.raw({'$', 'M', '<', 200, 50, 1, 2, 3}).none);
  CHECK(b.fc.counters.rx_bad_crc == 1);
  CHECK(b.fc.counters.rx_bad_size == 1);
  CHECK(b.fc.counters.hil_frames == 0);
  CHECK(b.fc.state().z == 0);
  b.raw({0x00, '$', 0x13, 'M'});
  CHECK(as<IdentOut>(b.send(kMspIdent)).version == 240);
}

TEST_CASE("HIL state: no reply, state overwritten, counted") {
  Bench b;
  CHECK(b.hil(-1250, 9).none);
  CHECK(b.fc.state().z == -1250);
  CHECK(b.fc.counters.hil_frames == 1);
  CHECK(b.fc.counters.last_seq == 9);
  const QhHilStateIn bad = {10, 0, 20000, 0, 0, 0, 0, 0, 0, 7, 0, 0, 0};  // pitch > pi/2
  CHECK(b.send_struct(kMspQhHilState, bad).none);
  CHECK(b.fc.counters.rx_bad_value == 1);
  CHECK(b.fc.state().z == -1250);
}

TEST_CASE("ARM needs a fresh state; integrators reset on arm") {
  Bench b;
  CHECK(refused(b.arm(1), kMspQhArm));
  CHECK_FALSE(b.fc.armed());
  b.hil();
  b.now += proto::kFailsafeMs + 1;
  CHECK(refused(b.arm(1), kMspQhArm));  // stale
  b.hil();
  CHECK(as<QhArmOut>(b.arm(1)).armed == 1);
  CHECK(b.fc.armed());
  CHECK(as<QhArmOut>(b.arm(0)).armed == 0);
  CHECK_FALSE(b.fc.armed());
  CHECK(refused(b.arm(2), kMspQhArm));
  CHECK(b.fc.counters.rx_bad_value == 1);

  // Wind an integrator up while disarmed, then arm: it starts from zero.
  const QhSetpointIn sp = {0, 0, 0, -1000, 0, 0, 0};
  CHECK(acked(b.send_struct(kMspQhSetpoint, sp), kMspQhSetpoint));
  for (int i = 0; i < 5; ++i) {
    b.hil();
    b.fc.run();
  }
  CHECK(b.fc.controller().pid(kLoopAlt).integrator() != 0.0f);
  b.arm(1);
  CHECK(b.fc.controller().pid(kLoopAlt).integrator() == 0.0f);
  b.hil();
  b.fc.run();
  const float flying = b.fc.controller().pid(kLoopAlt).integrator();
  CHECK(flying != 0.0f);
  CHECK(as<QhArmOut>(b.arm(1)).armed == 1);  // repeated while armed: no reset
  CHECK(b.fc.controller().pid(kLoopAlt).integrator() == flying);
}

TEST_CASE("armed: the control law drives the motors; disarmed: motor_min") {
  Bench b;
  b.hil();
  b.fc.run();
  for (uint16_t v : b.fc.motors().us) CHECK(v == kMotorMinUs);
  b.arm(1);
  b.hil();
  REQUIRE(b.fc.due());
  b.fc.run();
  CHECK_FALSE(b.fc.due());
  for (uint16_t v : b.fc.motors().us) CHECK(v == kHoverUs);  // level, on target
  const MotorOut m = as<MotorOut>(b.send(kMspMotor));
  CHECK(+m.motor[0] == kHoverUs);
  CHECK(+m.motor[4] == 0);
  b.arm(0);
  for (uint16_t v : b.fc.motors().us) CHECK(v == kMotorMinUs);  // at once, before any run()
}

TEST_CASE("failsafe: silence > failsafe_ms disarms, sets the flag, needs a fresh state to re-arm") {
  Bench b;
  b.hil();
  b.arm(1);
  b.fc.run();
  b.now += proto::kFailsafeMs;
  b.fc.tick(b.now);
  CHECK(b.fc.armed());  // exactly failsafe_ms: still fine
  b.now += 1;
  b.fc.tick(b.now);
  CHECK_FALSE(b.fc.armed());
  for (uint16_t v : b.fc.motors().us) CHECK(v == kMotorMinUs);
  CHECK(b.fc.counters.failsafe_count == 1);
  const uint8_t failsafe_bit = 1 << static_cast<uint8_t>(Flags::failsafe);
  const uint8_t hil_bit = 1 << static_cast<uint8_t>(Flags::hil_active);
  CHECK((b.fc.flags(b.now) & failsafe_bit) != 0);
  CHECK((b.fc.flags(b.now) & hil_bit) == 0);
  CHECK_FALSE(b.fc.hil_streaming(b.now));
  b.fc.tick(b.now + 50);
  CHECK(b.fc.counters.failsafe_count == 1);  // once per loss
  CHECK(refused(b.arm(1), kMspQhArm));
  b.hil();
  CHECK((b.fc.flags(b.now) & hil_bit) != 0);
  CHECK(b.fc.hil_streaming(b.now));
  CHECK(as<QhArmOut>(b.arm(1)).armed == 1);
  CHECK((b.fc.flags(b.now) & failsafe_bit) == 0);
}

TEST_CASE("the failsafe period is the configured one") {
  Bench b;
  QhConfigOut c = b.fc.config().sys;
  c.failsafe_ms = 300;
  CHECK(acked(b.send_struct(kMspQhSetConfig, c), kMspQhSetConfig));
  b.hil();
  b.arm(1);
  b.now += 250;
  b.fc.tick(b.now);
  CHECK(b.fc.armed());
  b.now += 51;
  b.fc.tick(b.now);
  CHECK_FALSE(b.fc.armed());
}

TEST_CASE("STATUS: cycle time, i2c errors, sensors, ARM and HIL boxes") {
  Bench b;
  b.fc.record_cycle(321);      // the control law's time is not the loop's
  b.fc.counters.loop_us = 1004;
  StatusOut s = as<StatusOut>(b.send(kMspStatus));
  CHECK(+s.cycle_time == 1004);
  CHECK(+s.i2c_errors == 3);
  CHECK(+s.sensors == 0);
  CHECK(+s.flags == 0);
  b.hil();
  b.arm(1);
  s = as<StatusOut>(b.send(kMspStatus));
  CHECK(+s.flags == 3);

  fc::Config c;
  fc::config_defaults(c);
  b.fc.begin(c, ConfigStatus::loaded, true);
  CHECK(as<StatusOut>(b.send(kMspStatus)).sensors == 1);
  b.fc.set_baro_present(true);
  CHECK(as<StatusOut>(b.send(kMspStatus)).sensors == 3);  // ACC | BARO
}

TEST_CASE("QH_BARO: a board without a barometer reports zeros") {
  Bench b;
  const QhBaroOut r = as<QhBaroOut>(b.send(kMspQhBaro));
  CHECK(+r.present == 0);
  CHECK(+r.pressure == 0);
  CHECK(+r.samples == 0);
}

TEST_CASE("RAW_IMU and ANALOG's vbat come from the board; BOX: ARM on AUX1 high") {
  Bench b;
  const RawImuOut r = as<RawImuOut>(b.send(kMspRawImu));
  CHECK(+r.acc[2] == 512);
  CHECK(+r.gyro[0] == 4);
  const AnalogOut a = as<AnalogOut>(b.send(kMspAnalog));
  CHECK(+a.vbat == 111);
  CHECK(+a.amperage == 0);
  const BoxOut box = as<BoxOut>(b.send(kMspBox));
  CHECK(+box.box[0] == 1 << 2);  // MultiWii: bits 0-2 = AUX1 low, mid, high
  CHECK(+box.box[1] == 0);
}

TEST_CASE("ATTITUDE in 0.1 deg and deg; ALTITUDE in cm with altitude = -z") {
  Bench b;
  const QhHilStateIn s = {1, 5236, -2618, -15708, 0, 0, 0, 0, 0, -1250, 0, 0, 300, };
  b.send_struct(kMspQhHilState, s);  // roll 30 deg, pitch -15 deg, yaw -90 deg, 1.25 m up
  const AttitudeOut a = as<AttitudeOut>(b.send(kMspAttitude));
  CHECK(+a.roll == 300);
  CHECK(+a.pitch == -150);
  CHECK(+a.heading == -90);
  const AltitudeOut h = as<AltitudeOut>(b.send(kMspAltitude));
  CHECK(+h.altitude == 125);
  CHECK(+h.vario == -30);  // sinking at 0.3 m/s
}

TEST_CASE("PID: the u8 view with each loop's slot and scale; PIDNAMES and BOXNAMES text") {
  Bench b;
  const PidOut p = as<PidOut>(b.send(kMspPid));
  CHECK(+p.pid[0] == 200);  // roll kp 400 / 2
  CHECK(+p.pid[1] == 250);  // ki 250 / 1
  CHECK(+p.pid[2] == 250);  // kd 25 / 0.1
  CHECK(+p.pid[6] == 68);   // yaw kp 270 / 4, rounded
  const LoopDefaults& pos = kLoopDefaults[kLoopPosX];
  CHECK(+p.pid[12] == static_cast<int>(pos.kp / pos.msp_scale[0] + 0.5f));  // rounded
  CHECK(+p.pid[15] == 0);   // PosR: no loop
  const Reply names = b.send(kMspPidnames);
  CHECK(std::string(names.payload.begin(), names.payload.end()) == kPidnamesText);
  const Reply boxes = b.send(kMspBoxnames);
  CHECK(std::string(boxes.payload.begin(), boxes.payload.end()) == "ARM;HIL;");
}

TEST_CASE("SET_PID: changed slots retune, unchanged ones keep full precision") {
  Bench b;
  const QhSetGainsIn yaw = set_gains(kLoopYaw, 271.3f, 10.0f, 110.0f, 60.0f, 200.0f);
  CHECK(acked(b.send_struct(kMspQhSetGains, yaw), kMspQhSetGains));
  PidOut p = as<PidOut>(b.send(kMspPid));
  p.pid[0] = 100;  // roll kp -> 200
  p.pid[12] = 50;  // pos kp -> 0.1, both pos_x and pos_y
  CHECK(acked(b.send_struct(kMspSetPid, p), kMspSetPid));
  const fc::Config& c = b.fc.config();
  CHECK(c.gains[kLoopRoll].kp == doctest::Approx(200.0f));
  CHECK(c.gains[kLoopRoll].kd == doctest::Approx(kLoopDefaults[kLoopRoll].kd));  // via its byte
  CHECK(c.gains[kLoopRoll].i_limit == 60.0f);
  CHECK(c.gains[kLoopYaw].kp == 271.3f);
  CHECK(c.gains[kLoopPosX].kp == doctest::Approx(0.1f));
  CHECK(c.gains[kLoopPosY].kp == doctest::Approx(0.1f));
  CHECK(c.gains[kLoopPosY].kd == doctest::Approx(kLoopDefaults[kLoopPosY].kd));  // via its byte
}

TEST_CASE("QH_GAINS / QH_SET_GAINS: full-precision floats, NaN, Inf, negative refused") {
  Bench b;
  const QhGainsOut g = as<QhGainsOut>(b.send_struct(kMspQhGains, QhGainsIn{kLoopAlt}));
  CHECK(+g.loop == kLoopAlt);
  CHECK(+g.kp == kLoopDefaults[kLoopAlt].kp);
  CHECK(+g.out_limit == kLoopDefaults[kLoopAlt].out_limit);
  CHECK(refused(b.send_struct(kMspQhGains, QhGainsIn{kLoopCount}), kMspQhGains));

  const QhSetGainsIn pitch = set_gains(kLoopPitch, 1.5f, 2.5f, 3.25f, 40.0f, 300.0f);
  CHECK(acked(b.send_struct(kMspQhSetGains, pitch), kMspQhSetGains));
  const QhGainsOut p = as<QhGainsOut>(b.send_struct(kMspQhGains, QhGainsIn{kLoopPitch}));
  CHECK(+p.kp == 1.5f);
  CHECK(+p.kd == 3.25f);
  CHECK(+p.out_limit == 300.0f);
  const uint16_t bad_before = b.fc.counters.rx_bad_value;
  for (const QhSetGainsIn& bad :
       {set_gains(kLoopPitch, NAN, 0, 0, 1, 1), set_gains(kLoopPitch, 1, INFINITY, 0, 1, 1),
        set_gains(kLoopPitch, 1, 0, -1, 1, 1), set_gains(9, 1, 0, 0, 1, 1)}) {
    CHECK(refused(b.send_struct(kMspQhSetGains, bad), kMspQhSetGains));
  }
  CHECK(b.fc.counters.rx_bad_value == bad_before + 4);
  CHECK(b.fc.config().gains[kLoopPitch].kp == 1.5f);
}

TEST_CASE("QH_SETPOINT: modes and ranges") {
  Bench b;
  const QhSetpointIn pos = {1, 750, 0, -1250, 0, 0, 0};
  CHECK(acked(b.send_struct(kMspQhSetpoint, pos), kMspQhSetpoint));
  CHECK(b.fc.setpoint().mode == Mode::position);
  CHECK(b.fc.setpoint().x == 750);
  const QhSetpointIn bad_mode = {2, 0, 0, 0, 0, 0, 0};
  const QhSetpointIn bad_yaw = {0, 0, 0, 0, 31417, 0, 0};
  const QhSetpointIn bad_tilt = {0, 0, 0, 0, 0, 15709, 0};
  CHECK(refused(b.send_struct(kMspQhSetpoint, bad_mode), kMspQhSetpoint));
  CHECK(refused(b.send_struct(kMspQhSetpoint, bad_yaw), kMspQhSetpoint));
  CHECK(refused(b.send_struct(kMspQhSetpoint, bad_tilt), kMspQhSetpoint));
  CHECK(b.fc.counters.rx_bad_value == 3);
  CHECK(b.fc.setpoint().x == 750);
  const uint8_t position_bit = 1 << static_cast<uint8_t>(Flags::position_mode);
  CHECK((b.fc.flags(b.now) & position_bit) != 0);
}

TEST_CASE("QH_TELEMETRY carries targets, controls, motors, state and counters") {
  Bench b;
  const QhSetpointIn sp = {0, 0, 0, -1000, 1000, 500, -500};
  b.send_struct(kMspQhSetpoint, sp);
  b.hil(0, 42);
  b.arm(1);
  b.hil(0, 43);
  b.fc.run();
  b.fc.record_cycle(250);
  b.raw({'$', 'M', '<', 0, 1, 0});  // bad crc
  const QhTelemetryOut t = as<QhTelemetryOut>(b.send(kMspQhTelemetry));
  CHECK((+t.flags & 3) == 3);
  CHECK(+t.source == static_cast<uint8_t>(Source::hil));
  CHECK(+t.roll_sp == 500);
  CHECK(+t.pitch_sp == -500);
  CHECK(+t.yaw_sp == 1000);
  CHECK(+t.z_sp == -1000);
  CHECK(+t.ur > 0);
  CHECK(+t.up < 0);
  CHECK(+t.uy > 0);
  CHECK(+t.uz > static_cast<int16_t>(kHoverUs));
  CHECK(+t.motor[0] == b.fc.motors().us[0]);
  CHECK(+t.cycle_us == 250);
  CHECK(+t.cycle_max_us == 250);
  CHECK(+t.hil_frames == 2);
  CHECK(+t.rx_bad_crc == 1);
  CHECK(+t.last_seq == 43);
}

TEST_CASE("QH_CONFIG / QH_SET_CONFIG: range checks, refused while armed") {
  Bench b;
  QhConfigOut c = as<QhConfigOut>(b.send(kMspQhConfig));
  CHECK(+c.failsafe_ms == kFailsafeMs);
  CHECK(+c.hover_us == kHoverUs);
  CHECK(+c.motor_idle_us == kMotorIdleUs);
  c.hover_us = 1400;
  CHECK(acked(b.send_struct(kMspQhSetConfig, c), kMspQhSetConfig));
  CHECK(as<QhConfigOut>(b.send(kMspQhConfig)).hover_us == 1400);
  QhConfigOut bad = c;
  bad.motor_max_us = 900;
  CHECK(refused(b.send_struct(kMspQhSetConfig, bad), kMspQhSetConfig));
  CHECK(b.fc.counters.rx_bad_value == 1);
  b.hil();
  b.arm(1);
  c.hover_us = 1500;
  CHECK(refused(b.send_struct(kMspQhSetConfig, c), kMspQhSetConfig));
  CHECK(b.fc.config().sys.hover_us == 1400);
}

TEST_CASE("EEPROM_WRITE saves the current config, not while armed") {
  Bench b;
  b.send_struct(kMspQhSetGains, set_gains(kLoopRoll, 111.0f, 1, 1, 1, 1));
  CHECK(acked(b.send(kMspEepromWrite), kMspEepromWrite));
  CHECK(b.board.saves == 1);
  CHECK(b.board.saved.gains[kLoopRoll].kp == 111.0f);
  b.hil();
  b.arm(1);
  CHECK(refused(b.send(kMspEepromWrite), kMspEepromWrite));
  CHECK(b.board.saves == 1);
}

TEST_CASE("QH_BOARD_INFO: reset cause, config status and version, stack, tick rate, build") {
  Bench b;
  fc::Config c;
  fc::config_defaults(c);
  b.fc.begin(c, ConfigStatus::defaults_bad_checksum, false);
  const QhBoardInfoOut i = as<QhBoardInfoOut>(b.send(kMspQhBoardInfo));
  CHECK(+i.reset_cause == 0x08);
  CHECK(+i.config_status == static_cast<uint8_t>(ConfigStatus::defaults_bad_checksum));
  CHECK(+i.config_version == fc::kConfigVersion);
  CHECK(+i.stack_free == 4321);
  CHECK(+i.tick_hz == kTickHz);
  CHECK(i.build_hash == 0x1234abcdUL);
}

TEST_CASE("SET_RAW_RC: no reply, values <= 900 ignored, lapses 125 ms after the last frame") {
  Bench b;
  RcOut rc = as<RcOut>(b.send(kMspRc));
  CHECK(+rc.channel[0] == 1500);
  CHECK(+rc.channel[3] == 1000);
  const SetRawRcIn in = {{1600, 900, 0, 1200, 2000, 1000, 1000, 1000}};
  CHECK(b.send_struct(kMspSetRawRc, in).none);
  rc = as<RcOut>(b.send(kMspRc));
  CHECK(+rc.channel[0] == 1600);
  CHECK(+rc.channel[1] == 1500);
  CHECK(+rc.channel[2] == 1500);
  CHECK(+rc.channel[3] == 1200);
  CHECK(+rc.channel[4] == 2000);
  b.now += 125;
  CHECK(as<RcOut>(b.send(kMspRc)).channel[0] == 1600);
  b.now += 1;
  CHECK(as<RcOut>(b.send(kMspRc)).channel[0] == 1500);
}

TEST_CASE("DEBUG: HIL age, cycle times") {
  Bench b;
  b.hil();
  b.now += 7;
  b.fc.record_cycle(100);
  b.fc.record_cycle(90);
  const DebugOut d = as<DebugOut>(b.send(kMspDebug));
  CHECK(+d.debug[0] == 7);
  CHECK(+d.debug[1] == 90);
  CHECK(+d.debug[2] == 100);
}

TEST_CASE("every reply fits one frame buffer and the MultiWii TX budget") {
  Bench b;
  b.hil();
  for (int id = 0; id < 256; ++id) {
    uint8_t payload[64] = {};
    for (uint8_t size = 0; size <= 64; size = static_cast<uint8_t>(size ? size * 2 : 1)) {
      const Reply r = b.send(static_cast<uint8_t>(id), payload, size);
      if (!r.none) CHECK(r.payload.size() + 6 <= fc::kMspFrameMax);
    }
  }
}

constexpr uint32_t kKey = 0x5EC2E7ULL;  // the user's, set by the lock that locks the board

TEST_CASE("the config lock refuses and counts every write, keeps reads, and needs its key") {
  Bench b;
  CHECK(refused(b.send_struct(kMspQhLock, QhLockIn{1, 0}), kMspQhLock));  // no key
  CHECK(b.board.lock_saves == 0);
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{1, kKey})).locked == 1);
  CHECK(b.board.lock_saves == 1);
  CHECK(b.board.lock_saved);
  CHECK(b.board.key_saved == kKey);
  CHECK(refused(b.send_struct(kMspQhSetGains, set_gains(kLoopRoll, 111.0f, 1, 1, 1, 1)),
                kMspQhSetGains));
  CHECK(refused(b.send(kMspEepromWrite), kMspEepromWrite));
  const uint8_t pid[30] = {};
  CHECK(refused(b.send(kMspSetPid, pid, sizeof pid), kMspSetPid));
  const QhConfigOut sys = b.fc.config().sys;
  CHECK(refused(b.send_struct(kMspQhSetConfig, sys), kMspQhSetConfig));
  const uint8_t save = static_cast<uint8_t>(TrajCmd::save);
  CHECK(refused(b.send(kMspQhTrajCmd, &save, 1), kMspQhTrajCmd));
  CHECK(b.board.saves == 0);
  CHECK(b.fc.config().gains[kLoopRoll].kp != 111.0f);
  // Reads, flight and trajectory status go on.
  CHECK(as<QhGainsOut>(b.send_struct(kMspQhGains, QhGainsIn{kLoopRoll})).loop == kLoopRoll);
  const uint8_t status = static_cast<uint8_t>(TrajCmd::status);
  CHECK(!refused(b.send(kMspQhTrajCmd, &status, 1), kMspQhTrajCmd));
  const QhLockOut r = as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{2, 0}));  // report
  CHECK(r.locked == 1);
  CHECK(r.refused == 5);
  CHECK(b.fc.counters.lock_refused == 5);
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{0, kKey})).locked == 0);
  CHECK_FALSE(b.board.lock_saved);
  CHECK(acked(b.send_struct(kMspQhSetGains, set_gains(kLoopRoll, 111.0f, 1, 1, 1, 1)),
              kMspQhSetGains));
}

TEST_CASE("the lock cannot be changed while armed, nor with a bad mode") {
  Bench b;
  b.hil();
  b.arm(1);
  CHECK(refused(b.send_struct(kMspQhLock, QhLockIn{1, kKey}), kMspQhLock));
  CHECK(b.board.lock_saves == 0);
  CHECK(refused(b.send_struct(kMspQhLock, QhLockIn{3, kKey}), kMspQhLock));
}

TEST_CASE("wrong keys are counted and each makes the next wait twice as long, up to a cap") {
  Bench b;
  b.msp.set_lock(true, kKey);  // as stored: locked with the user's key
  uint32_t expect = proto::kLockDelayMs;
  for (int n = 1; n <= 20; ++n) {
    CHECK(refused(b.send_struct(kMspQhLock, QhLockIn{0, kKey + n}), kMspQhLock));
    const QhLockOut r = as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{2, 0}));
    CHECK(r.bad_keys == n);
    CHECK(r.wait_ms == expect);
    // during the wait even the right key is refused, and not counted
    CHECK(refused(b.send_struct(kMspQhLock, QhLockIn{0, kKey}), kMspQhLock));
    b.now += r.wait_ms;
    expect = expect * 2 < proto::kLockDelayMaxMs ? expect * 2 : proto::kLockDelayMaxMs;
  }
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{2, 0})).bad_keys == 20);
  CHECK(b.board.lock_saves == 0);
  // after the wait the right key unlocks, and the next wrong key waits the shortest again
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{0, kKey})).locked == 0);
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{1, kKey + 7})).locked == 1);
  CHECK(refused(b.send_struct(kMspQhLock, QhLockIn{0, kKey}), kMspQhLock));  // now key + 7
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{2, 0})).wait_ms == proto::kLockDelayMs);
}

TEST_CASE("a locked board keeps its key: locking it again needs that key") {
  Bench b;
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{1, kKey})).locked == 1);
  CHECK(refused(b.send_struct(kMspQhLock, QhLockIn{1, kKey + 1}), kMspQhLock));
  CHECK(b.board.key_saved == kKey);
  CHECK(as<QhLockOut>(b.send_struct(kMspQhLock, QhLockIn{2, 0})).bad_keys == 1);
}
