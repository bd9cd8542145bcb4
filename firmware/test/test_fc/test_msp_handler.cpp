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

TEST_CASE("wrong write sizes are counted and refused; silent ids stay silent") {
  Bench b;
  const uint8_t one = 1;
  CHECK(refused(b.send(kMspQhArm), kMspQhArm));
  CHECK(refused(b.send(kMspSetPid, &one, 1), kMspSetPid));
  CHECK(b.send(kMspQhHilState, &one, 1).none);
  CHECK(b.send(kMspSetRawRc, &one, 1).none);
  const uint8_t seven[14] = {};  // 3 channels: fewer than roll, pitch, yaw, throttle
  CHECK(b.send(kMspSetRawRc, seven, 6).none);
  CHECK(b.send(kMspSetRawRc, seven, 9).none);  // half a channel
  CHECK(b.fc.counters.rx_bad_size == 6);
  CHECK(b.fc.counters.hil_frames == 0);
  CHECK_FALSE(b.fc.rc_live(b.now));
}

TEST_CASE("a read's payload is ignored, as MultiWii 2.4 does") {
  Bench b;
  const uint8_t junk[64] = {1, 2, 3};
  for (uint8_t size : {1, 2, 7, 64}) {
    CHECK(as<IdentOut>(b.send(kMspIdent, junk, size)).version == 240);
    CHECK(as<PidOut>(b.send(kMspPid, junk, size)).pid[0] == as<PidOut>(b.send(kMspPid)).pid[0]);
  }
  CHECK(acked(b.send(kMspEepromWrite, junk, 3), kMspEepromWrite));
  CHECK(b.fc.counters.rx_bad_size == 0);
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
  b.fc.record_cycle(321);  // the control law's time is not the loop's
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
  const QhHilStateIn s = {
      1, 5236, -2618, -15708, 0, 0, 0, 0, 0, -1250, 0, 0, 300,
  };
  b.send_struct(kMspQhHilState, s);  // roll 30 deg, pitch -15 deg, yaw -90 deg, 1.25 m up
  const AttitudeOut a = as<AttitudeOut>(b.send(kMspAttitude));
  CHECK(+a.roll == 300);
  CHECK(+a.pitch == -150);
  CHECK(+a.heading == -90);
  const AltitudeOut h = as<AltitudeOut>(b.send(kMspAltitude));
  CHECK(+h.altitude == 125);
  CHECK(+h.vario == -30);  // sinking at 0.3 m/s
}

TEST_CASE("ALTITUDE: the barometer's estimate unless states stream") {
  Bench b;
  b.fc.set_baro_present(true);
  b.fc.onboard_altitude(-2000, 150);  // 2 m up, sinking at 0.15 m/s
  AltitudeOut h = as<AltitudeOut>(b.send(kMspAltitude));
  CHECK(+h.altitude == 200);
  CHECK(+h.vario == -15);
  b.hil(-1250);  // a HIL stream's state wins while it streams
  h = as<AltitudeOut>(b.send(kMspAltitude));
  CHECK(+h.altitude == 125);
  b.now += kFailsafeMs + 1;
  CHECK(as<AltitudeOut>(b.send(kMspAltitude)).altitude == 200);
}

TEST_CASE("PID: the u8 view with each loop's slot and scale; PIDNAMES and BOXNAMES text") {
  Bench b;
  const PidOut p = as<PidOut>(b.send(kMspPid));
  CHECK(+p.pid[0] == 180);  // roll kp 900 / 5
  CHECK(+p.pid[1] == 200);  // ki 400 / 2
  CHECK(+p.pid[2] == 220);  // kd 110 / 0.5
  CHECK(+p.pid[6] == 68);   // yaw kp 270 / 4, rounded
  const LoopDefaults& pos = kLoopDefaults[kLoopPosX];
  CHECK(+p.pid[12] == static_cast<int>(pos.kp / pos.msp_scale[0] + 0.5f));  // rounded
  // PosR, NavR, LEVEL, MAG, VEL: no loop flies them; MultiWii 2.4's defaults
  const uint8_t unflown[15] = {34, 14, 53, 25, 33, 83, 90, 10, 100, 40, 0, 0, 0, 0, 0};
  CHECK(Bytes(p.pid + 15, p.pid + 30) == Bytes(unflown, unflown + 15));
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
  p.pid[0] = 100;  // roll kp -> 500
  p.pid[12] = 50;  // pos kp -> 0.1, both pos_x and pos_y
  CHECK(acked(b.send_struct(kMspSetPid, p), kMspSetPid));
  const fc::Config& c = b.fc.config();
  CHECK(c.gains[kLoopRoll].kp == doctest::Approx(500.0f));
  CHECK(c.gains[kLoopRoll].kd == doctest::Approx(kLoopDefaults[kLoopRoll].kd));  // via its byte
  CHECK(c.gains[kLoopRoll].i_limit == 60.0f);
  CHECK(c.gains[kLoopYaw].kp == 271.3f);
  CHECK(c.gains[kLoopPosX].kp == doctest::Approx(0.1f));
  CHECK(c.gains[kLoopPosY].kp == doctest::Approx(0.1f));
  CHECK(c.gains[kLoopPosY].kd == doctest::Approx(kLoopDefaults[kLoopPosY].kd));  // via its byte
}

TEST_CASE("SET_PID keeps all 30 bytes: PID reads them back, EEPROM_WRITE saves them") {
  Bench b;
  PidOut in;
  for (uint8_t i = 0; i < 30; ++i) in.pid[i] = static_cast<uint8_t>(i + 1);
  CHECK(acked(b.send_struct(kMspSetPid, in), kMspSetPid));
  const PidOut back = as<PidOut>(b.send(kMspPid));
  CHECK(Bytes(back.pid, back.pid + 30) == Bytes(in.pid, in.pid + 30));
  CHECK(acked(b.send(kMspEepromWrite), kMspEepromWrite));
  Bench rebooted;
  rebooted.fc.begin(b.board.saved, ConfigStatus::loaded, false);
  const PidOut saved = as<PidOut>(rebooted.send(kMspPid));
  CHECK(Bytes(saved.pid, saved.pid + 30) == Bytes(in.pid, in.pid + 30));
}

// A MultiWii 2.4 setting that is stored: the set acks, the get reads it back, EEPROM_WRITE
// saves it and RESET_CONF restores the default.
template <class Out>
void check_stored(uint8_t get, uint8_t set, const Out& value) {
  Bench b;
  const Out before = as<Out>(b.send(get));
  CHECK(acked(b.send_struct(set, value), set));
  const Out back = as<Out>(b.send(get));
  CHECK(memcmp(&back, &value, sizeof value) == 0);
  CHECK(acked(b.send(kMspEepromWrite), kMspEepromWrite));
  Bench rebooted;
  rebooted.fc.begin(b.board.saved, ConfigStatus::loaded, false);
  const Out saved = as<Out>(rebooted.send(get));
  CHECK(memcmp(&saved, &value, sizeof value) == 0);
  CHECK(acked(b.send(kMspResetConf), kMspResetConf));
  const Out reset = as<Out>(b.send(get));
  CHECK(memcmp(&reset, &before, sizeof before) == 0);
  CHECK(b.board.saves == 2);  // RESET_CONF saves the factory settings
}

TEST_CASE("RC_TUNING / SET_RC_TUNING: 7 bytes, 2.4's defaults, stored") {
  Bench b;
  const RcTuningOut d = as<RcTuningOut>(b.send(kMspRcTuning));
  CHECK(+d.rc_rate == 90);
  CHECK(+d.rc_expo == 65);
  CHECK(+d.thr_mid == 50);
  CHECK(+d.roll_pitch_rate + d.yaw_rate + d.dyn_thr_pid + d.thr_expo == 0);
  check_stored(kMspRcTuning, kMspSetRcTuning, SetRcTuningIn{10, 20, 30, 40, 50, 60, 70});
}

TEST_CASE("ACC_TRIM / SET_ACC_TRIM: roll and pitch i16, stored") {
  Bench b;
  const AccTrimOut d = as<AccTrimOut>(b.send(kMspAccTrim));
  CHECK(+d.roll == 0);
  CHECK(+d.pitch == 0);
  check_stored(kMspAccTrim, kMspSetAccTrim, SetAccTrimIn{-12, 345});
}

TEST_CASE("SERVO_CONF / SET_SERVO_CONF: 8 x (min, max, middle, rate), 2.4's defaults, stored") {
  Bench b;
  const ServoConfOut d = as<ServoConfOut>(b.send(kMspServoConf));
  for (uint8_t i = 0; i < 8; ++i) {
    const uint8_t* c = d.conf + 7 * i;
    CHECK((c[0] | c[1] << 8) == 1020);
    CHECK((c[2] | c[3] << 8) == 2000);
    CHECK((c[4] | c[5] << 8) == 1500);
    CHECK(+c[6] == 100);
  }
  SetServoConfIn v;
  for (uint8_t i = 0; i < sizeof v.conf; ++i) v.conf[i] = static_cast<uint8_t>(3 * i + 1);
  check_stored(kMspServoConf, kMspSetServoConf, v);
}

TEST_CASE("BOX / SET_BOX: activation bits per box; the ARM box's arm the board") {
  Bench b;
  const BoxOut d = as<BoxOut>(b.send(kMspBox));
  CHECK(+d.box[0] == 1 << 2);                                // ARM: AUX1 high
  CHECK(+d.box[1] == 0);                                     // HIL: the link, not a switch
  check_stored(kMspBox, kMspSetBox, SetBoxIn{{1 << 4, 0}});  // ARM: AUX2 middle
  // ARM on AUX2 middle: AUX1 high no longer arms, AUX2 middle does (throttle low).
  b.hil();
  CHECK(acked(b.send_struct(kMspSetBox, SetBoxIn{{1 << 4, 0}}), kMspSetBox));
  const auto rc = [&](uint16_t aux1, uint16_t aux2) {
    const SetRawRcIn in = {{1500, 1500, 1500, 1000, aux1, aux2, 1000, 1000}};
    b.send_struct(kMspSetRawRc, in);
    b.now += 20;
    b.hil();
  };
  rc(1000, 1000);
  rc(2000, 1000);
  CHECK_FALSE(b.fc.armed());
  rc(2000, 1500);
  CHECK(b.fc.armed());
  rc(2000, 2000);
  CHECK_FALSE(b.fc.armed());
}

TEST_CASE("BOXIDS: each box's permanent id, ARM 0") {
  Bench b;
  const BoxidsOut r = as<BoxidsOut>(b.send(kMspBoxids));
  CHECK(+r.id[0] == 0);
  CHECK(+r.id[1] == kMwBoxIds[1]);
  CHECK(kMwBoxIds[1] > 21);  // past 2.4's permanent ids
}

TEST_CASE("SERVO: 16 bytes, a quad's idle servos as 2.4 reports them") {
  Bench b;
  const ServoOut r = as<ServoOut>(b.send(kMspServo));
  for (uint8_t i = 0; i < 7; ++i) CHECK(+r.servo[i] == 1500);
  CHECK(+r.servo[7] == 1000);
}

TEST_CASE("MOTOR_PINS: the motors' Mega pins (rear, right, left, front), 0 for the rest") {
  Bench b;
  const MotorPinsOut r = as<MotorPinsOut>(b.send(kMspMotorPins));
  const uint8_t want[8] = {3, 5, 6, 2, 0, 0, 0, 0};
  CHECK(Bytes(r.pin, r.pin + 8) == Bytes(want, want + 8));
}

TEST_CASE("MISC / SET_MISC: 22 bytes; min_throttle is the armed idle, the rest stored") {
  Bench b;
  MiscOut m = as<MiscOut>(b.send(kMspMisc));
  CHECK(+m.min_throttle == kMotorIdleUs);
  CHECK(+m.max_throttle == kMotorMaxUs);
  CHECK(+m.min_command == kMotorMinUs);
  CHECK(+m.power_trigger + m.failsafe_throttle + m.arm_count + m.lifetime + m.vbat_scale == 0);
  SetMiscIn in;
  memcpy(&in, &m, sizeof in);
  in.min_throttle = 1150;  // 2.4's MINTHROTTLE
  in.max_throttle = 1850;  // a 2.4 constant: not set
  in.min_command = 900;    // likewise
  in.power_trigger = 7, in.failsafe_throttle = 1200, in.arm_count = 5, in.lifetime = 99;
  in.mag_declination = -35, in.vbat_scale = 131, in.vbat_warn1 = 107, in.vbat_warn2 = 99,
  in.vbat_crit = 93;
  CHECK(acked(b.send_struct(kMspSetMisc, in), kMspSetMisc));
  CHECK(b.fc.config().sys.motor_idle_us == 1150);
  m = as<MiscOut>(b.send(kMspMisc));
  CHECK(+m.min_throttle == 1150);
  CHECK(+m.max_throttle == kMotorMaxUs);
  CHECK(+m.min_command == kMotorMinUs);
  CHECK(+m.power_trigger == 7);
  CHECK(+m.failsafe_throttle == 1200);
  CHECK(+m.arm_count == 0);  // no permanent log
  CHECK(+m.lifetime == 0);
  CHECK(+m.mag_declination == -35);
  CHECK(+m.vbat_scale == 131);
  CHECK(+m.vbat_crit == 93);
  in.min_throttle = 1400;  // above hover_us: QH_SET_CONFIG's checks refuse it
  CHECK(refused(b.send_struct(kMspSetMisc, in), kMspSetMisc));
  CHECK(b.fc.config().sys.motor_idle_us == 1150);
}

TEST_CASE("RESET_CONF: factory settings, saved; refused while armed") {
  Bench b;
  CHECK(acked(b.send_struct(kMspQhSetGains, set_gains(kLoopRoll, 1, 2, 3, 4, 5)), kMspQhSetGains));
  CHECK(acked(b.send_struct(kMspSetRcTuning, SetRcTuningIn{1, 2, 3, 4, 5, 6, 7}), kMspSetRcTuning));
  b.hil();
  CHECK(as<QhArmOut>(b.arm(1)).armed == 1);
  CHECK(refused(b.send(kMspResetConf), kMspResetConf));
  CHECK(b.fc.config().gains[kLoopRoll].kp == 1.0f);
  b.arm(0);
  CHECK(acked(b.send(kMspResetConf), kMspResetConf));
  CHECK(b.fc.config().gains[kLoopRoll].kp == kLoopDefaults[kLoopRoll].kp);
  CHECK(as<RcTuningOut>(b.send(kMspRcTuning)).rc_rate == 90);
  CHECK(b.board.saves == 1);
  CHECK(b.board.saved.gains[kLoopRoll].kp == kLoopDefaults[kLoopRoll].kp);
}

TEST_CASE("ACC_CALIBRATION: the mean of 512 samples at rest, less 1 g on z; no arming meanwhile") {
  Bench b;
  CHECK(acked(b.send(kMspAccCalibration), kMspAccCalibration));
  CHECK(b.fc.acc_calibrating());
  b.hil();
  for (int i = 0; i < 511; ++i) {
    const int16_t chip[3] = {static_cast<int16_t>(40 + i % 3 - 1), -25, 4096 + 70};
    CHECK_FALSE(b.fc.acc_calibration_sample(chip));
  }
  CHECK(b.fc.acc_calibrating());
  CHECK(refused(b.arm(1), kMspQhArm));  // no arming while calibrating
  const int16_t last[3] = {40, -25, 4096 + 70};
  CHECK(b.fc.acc_calibration_sample(last));
  CHECK_FALSE(b.fc.acc_calibrating());
  CHECK(b.fc.config().mw.acc_zero[0] == 40);
  CHECK(b.fc.config().mw.acc_zero[1] == -25);
  CHECK(b.fc.config().mw.acc_zero[2] == 70);
  b.hil();
  b.arm(1);
  CHECK(refused(b.send(kMspAccCalibration), kMspAccCalibration));
  CHECK_FALSE(b.fc.acc_calibrating());
}

TEST_CASE("SET_HEAD: the sticks' heading hold, degrees") {
  Bench b;
  fc::Config c = b.fc.config();
  c.sys.setpoint_source = static_cast<uint8_t>(SetpointSource::rc);
  REQUIRE(b.fc.set_sys(c.sys));
  b.hil();
  const SetRawRcIn sticks = {{1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000}};
  b.send_struct(kMspSetRawRc, sticks);
  REQUIRE(as<QhArmOut>(b.arm(1)).armed == 1);
  const auto head = [&](int16_t deg) {  // the setpoint follows at the next RC sample
    CHECK(acked(b.send_struct(kMspSetHead, SetHeadIn{deg}), kMspSetHead));
    b.now += 20;
    b.send_struct(kMspSetRawRc, sticks);
    return b.fc.rc_setpoint().yaw;
  };
  CHECK(head(-90) == doctest::Approx(-15708).epsilon(0.001));
  CHECK(head(270) == doctest::Approx(-15708).epsilon(0.001));  // = -90
  CHECK(head(180) == doctest::Approx(31416).epsilon(0.001));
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

TEST_CASE("SET_RAW_RC applies the channels it carries: 4, 6, 8 or more") {
  const uint16_t ch[18] = {1600, 1400, 1700, 1200, 2000, 1900, 1800, 1100, 1300,
                           1300, 1300, 1300, 1300, 1300, 1300, 1300, 1300, 1300};
  for (uint8_t n : {4, 6, 8, 12, 18}) {
    Bench b;
    CAPTURE(n);
    CHECK(b.send(kMspSetRawRc, ch, static_cast<uint8_t>(2 * n)).none);
    CHECK(b.fc.counters.rx_bad_size == 0);
    CHECK(b.fc.rc_live(b.now));
    const RcOut rc = as<RcOut>(b.send(kMspRc));
    for (uint8_t i = 0; i < kRcChannelCount; ++i) {
      CAPTURE(i);
      CHECK(+rc.channel[i] == (i < n ? ch[i] : 1000));  // the rest: the receiver's idle AUX
    }
  }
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
