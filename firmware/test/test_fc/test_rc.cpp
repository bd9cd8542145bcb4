// RC input: receiver/override merge and loss, the stick and switch arming state machine, the
// stick -> setpoint mapping, and the stabilizer's RC loss failsafe, end to end from PPM edges.
#include <doctest.h>
#include <string.h>

#include <vector>

#include "config.h"
#include "fastmath.h"
#include "ppm_signal.h"
#include "rc_commands.h"
#include "rc_input.h"
#include "stabilizer_fixture.h"
#include "rc_setpoint.h"
#include "stabilizer.h"

using namespace proto;

namespace {

constexpr uint16_t kArmBox = proto::kMwBoxActivate[0];  // the default: AUX1 high

struct Sticks {  // MultiWii order: roll, pitch, yaw, throttle, aux1..aux4
  uint16_t ch[8] = {1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000};
  Sticks& set(uint8_t i, uint16_t v) {
    ch[i] = v;
    return *this;
  }
};

Sticks arm_sticks() { return Sticks().set(kRcYaw, 2000); }
Sticks disarm_sticks() { return Sticks().set(kRcYaw, 1000); }

QhHilStateIn hil_frame(int16_t yaw = 0, int16_t x = 0, int16_t y = 0, int16_t z = 0) {
  QhHilStateIn f = {1, 0, 0, yaw, 0, 0, 0, x, y, z, 0, 0, 0};
  return f;
}

SetRawRcIn raw(const Sticks& s) {
  SetRawRcIn in;
  memcpy(in.channel, s.ch, sizeof in.channel);
  return in;
}

// Feeds a PPM frame of these channels to the stabilizer (the frame sent before it completes).
void ppm(fc::Stabilizer& st, PpmSignal& sig, const Sticks& s) {
  for (uint16_t t :
       sig.frame({s.ch[0], s.ch[1], s.ch[2], s.ch[3], s.ch[4], s.ch[5], s.ch[6], s.ch[7]})) {
    st.rc_edge(t, sig.now_ms);
  }
  st.tick(sig.now_ms);
}

}  // namespace

TEST_CASE("RcInput: idle without input; receiver frames; live for loss_ms") {
  fc::RcInput rc;
  uint16_t ch[8];
  rc.channels(0, ch);
  CHECK(memcmp(ch, fc::RcInput::kIdle, sizeof ch) == 0);
  CHECK_FALSE(rc.live(0));
  CHECK_FALSE(rc.expired(1000));  // never live: nothing to lose
  const Sticks s = Sticks().set(kRcRoll, 1600).set(kRcAux2, 2000);
  rc.receiver(s.ch, 100);
  rc.channels(100, ch);
  CHECK(ch[kRcRoll] == 1600);
  CHECK(ch[kRcAux2] == 2000);
  CHECK(rc.live(100 + kRcLossMs));
  CHECK_FALSE(rc.expired(100 + kRcLossMs));
  CHECK_FALSE(rc.live(101 + kRcLossMs));
  rc.channels(101 + kRcLossMs, ch);
  CHECK(ch[kRcRoll] == 1500);  // a lost receiver reads idle
  CHECK(rc.expired(101 + kRcLossMs));
  CHECK_FALSE(rc.expired(200 + kRcLossMs));  // once per loss
}

TEST_CASE("RcInput: SET_RAW_RC overrides channels above 900 us for 125 ms (MultiWii)") {
  fc::RcInput rc;
  const Sticks rx = Sticks().set(kRcRoll, 1400).set(kRcPitch, 1450).set(kRcThrottle, 1300);
  rc.receiver(rx.ch, 0);
  const uint16_t ovr[8] = {1600, 900, 0, 1700, 2000, 0, 0, 0};
  rc.override(ovr, 10);
  uint16_t ch[8];
  rc.channels(10, ch);
  CHECK(ch[kRcRoll] == 1600);   // overridden
  CHECK(ch[kRcPitch] == 1450);  // 900: the receiver's
  CHECK(ch[kRcYaw] == 1500);    // 0: the receiver's
  CHECK(ch[kRcThrottle] == 1700);
  CHECK(ch[kRcAux1] == 2000);
  rc.channels(10 + fc::RcInput::kOverrideLapseMs, ch);
  CHECK(ch[kRcRoll] == 1600);
  rc.channels(11 + fc::RcInput::kOverrideLapseMs, ch);
  CHECK(ch[kRcRoll] == 1400);  // lapsed: the receiver again
  // Each override frame replaces the last one whole.
  const uint16_t ovr2[8] = {0, 1550, 0, 0, 0, 0, 0, 0};
  rc.override(ovr2, 200);
  rc.channels(200, ch);
  CHECK(ch[kRcRoll] == 1400);  // not in this one
  CHECK(ch[kRcPitch] == 1550);
  rc.override(ovr2, 300);
  rc.channels(300, ch);
  CHECK(ch[kRcRoll] == 1500);  // the receiver is lost by now: idle
  CHECK(ch[kRcPitch] == 1550);
  // An override alone keeps RC live.
  CHECK(rc.live(300 + kRcLossMs));
}

TEST_CASE("stick arming: throttle low + yaw right held arm_hold_ms arms, once per hold") {
  fc::RcCommands cmd;
  uint32_t t = 0;
  for (; t < kRcArmHoldMs; t += 20)
    CHECK(cmd.update(arm_sticks().ch, t, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(arm_sticks().ch, t, kArmBox) == fc::kRcArm);
  CHECK(cmd.update(arm_sticks().ch, t + 20, kArmBox) == fc::kRcNoAction);  // still held: no repeat
  CHECK(cmd.update(arm_sticks().ch, t + 5000, kArmBox) == fc::kRcNoAction);
  // Released and held again: fires again.
  CHECK(cmd.update(Sticks().ch, t + 5020, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(arm_sticks().ch, t + 5040, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(arm_sticks().ch, t + 5040 + kRcArmHoldMs, kArmBox) == fc::kRcArm);
}

TEST_CASE("stick disarming: throttle low + yaw left held; an interrupted hold restarts") {
  fc::RcCommands cmd;
  CHECK(cmd.update(disarm_sticks().ch, 0, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(disarm_sticks().ch, 600, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(Sticks().ch, 620, kArmBox) == fc::kRcNoAction);  // yaw back to centre
  CHECK(cmd.update(disarm_sticks().ch, 640, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(disarm_sticks().ch, 640 + kRcArmHoldMs - 1, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(disarm_sticks().ch, 640 + kRcArmHoldMs, kArmBox) == fc::kRcDisarm);
}

TEST_CASE("stick commands need the throttle low and roll and pitch centred") {
  fc::RcCommands cmd;
  const Sticks high_throttle = arm_sticks().set(kRcThrottle, 1200);
  const Sticks rolled = arm_sticks().set(kRcRoll, 1950);
  const Sticks pitched = arm_sticks().set(kRcPitch, 1050);
  for (const Sticks* s : {&high_throttle, &rolled, &pitched}) {
    fc::RcCommands c;
    c.update(s->ch, 0, kArmBox);
    CHECK(c.update(s->ch, 2 * kRcArmHoldMs, kArmBox) == fc::kRcNoAction);
  }
  // Switching from the arm to the disarm hold restarts the clock.
  cmd.update(arm_sticks().ch, 0, kArmBox);
  cmd.update(disarm_sticks().ch, 900, kArmBox);
  CHECK(cmd.update(disarm_sticks().ch, 1000, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(disarm_sticks().ch, 1900, kArmBox) == fc::kRcDisarm);
}

TEST_CASE("AUX1: switching to high arms (throttle low), away from high disarms; edges only") {
  fc::RcCommands cmd;
  const Sticks on = Sticks().set(kRcAux1, 2000), mid = Sticks().set(kRcAux1, 1500);
  CHECK(cmd.update(on.ch, 0, kArmBox) == fc::kRcNoAction);  // high in the first sample: no edge
  CHECK(cmd.update(on.ch, 20, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(mid.ch, 40, kArmBox) == fc::kRcDisarm);
  CHECK(cmd.update(Sticks().ch, 60, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(on.ch, 80, kArmBox) == fc::kRcArm);
  CHECK(cmd.update(on.ch, 100, kArmBox) == fc::kRcNoAction);  // a level is no command
  CHECK(cmd.update(Sticks().ch, 120, kArmBox) == fc::kRcDisarm);
  // With the throttle up the switch does not arm (and it must be cycled to try again).
  CHECK(cmd.update(Sticks(on).set(kRcThrottle, 1500).ch, 140, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(on.ch, 160, kArmBox) == fc::kRcNoAction);
  // After an RC loss the positions are unknown: a switch already high does nothing.
  cmd.update(Sticks().ch, 180, kArmBox);
  cmd.lost();
  CHECK(cmd.update(on.ch, 500, kArmBox) == fc::kRcNoAction);
}

TEST_CASE("AUX3: switching to high starts the trajectory, away from high stops it") {
  fc::RcCommands cmd;
  cmd.update(Sticks().ch, 0, kArmBox);
  CHECK(cmd.update(Sticks().set(kRcAux3, 1900).ch, 20, kArmBox) == fc::kRcTrajStart);
  CHECK(cmd.update(Sticks().set(kRcAux3, 1900).ch, 40, kArmBox) == fc::kRcNoAction);
  CHECK(cmd.update(Sticks().set(kRcAux3, 1100).ch, 60, kArmBox) == fc::kRcTrajStop);
}

TEST_CASE("stick mapping: deadband, linear to the maximum at +-500 us, clamped") {
  const int32_t k = fc::stick_scale(kRcTiltMax);
  CHECK(fc::stick(1500, k) == 0);
  CHECK(fc::stick(1500 + kRcDeadbandUs, k) == 0);
  CHECK(fc::stick(1500 - kRcDeadbandUs, k) == 0);
  CHECK(fc::stick(2000, k) == kRcTiltMax);
  CHECK(fc::stick(1000, k) == -static_cast<int>(kRcTiltMax));
  CHECK(fc::stick(2100, k) == kRcTiltMax);
  CHECK(fc::stick(900, k) == -static_cast<int>(kRcTiltMax));
  const int mid = 1500 + kRcDeadbandUs + (500 - kRcDeadbandUs) / 2;
  CHECK(fc::stick(static_cast<uint16_t>(mid), k) ==
        doctest::Approx(kRcTiltMax / 2.0).epsilon(0.01));
  CHECK(fc::throttle_altitude(1000) == 0);
  CHECK(fc::throttle_altitude(950) == 0);
  CHECK(fc::throttle_altitude(1500) == kRcAltMax / 2);
  CHECK(fc::throttle_altitude(2000) == kRcAltMax);
  CHECK(fc::throttle_altitude(2050) == kRcAltMax);
  CHECK(fc::throttle_collective(1000, 1080, 2000) == 1080);
  CHECK(fc::throttle_collective(1500, 1080, 2000) == 1540);
  CHECK(fc::throttle_collective(2000, 1080, 2000) == 2000);
}

TEST_CASE("RC attitude mode: roll right +, pitch forward nose down, throttle -> altitude") {
  fc::RcSetpoint m;
  fc::State s = {};
  m.reset(s);
  fc::Setpoint sp = {};
  const Sticks st = Sticks().set(kRcRoll, 2000).set(kRcPitch, 2000).set(kRcThrottle, 1500);
  m.update(st.ch, s, 0, true, 1080, 2000, sp);
  CHECK(sp.mode == Mode::attitude);
  CHECK(sp.roll == kRcTiltMax);
  CHECK(sp.pitch == -static_cast<int>(kRcTiltMax));
  CHECK(sp.z == -static_cast<int>(kRcAltMax / 2));  // z is down
  CHECK(sp.collective_us == 0);
  CHECK(sp.yaw == 0);
  // Without an altitude measurement the throttle is the collective.
  m.update(st.ch, s, 20, false, 1080, 2000, sp);
  CHECK(sp.z == 0);
  CHECK(sp.collective_us == 1540);
}

TEST_CASE("RC yaw: the stick is a rate, integrated into a heading, wrapped at pi") {
  fc::RcSetpoint m;
  fc::State s = {};
  s.yaw = 1000;
  m.reset(s);
  fc::Setpoint sp = {};
  const Sticks right = Sticks().set(kRcYaw, 2000).set(kRcThrottle, 1500);
  uint32_t t = 0;
  m.update(right.ch, s, t, true, 1080, 2000, sp);  // the first sample sets the clock
  CHECK(sp.yaw == 1000);
  for (int i = 0; i < 50; ++i) m.update(right.ch, s, t += 20, true, 1080, 2000, sp);  // 1 s
  // 1.571 rad/s for 1 s, in 1e-4 rad
  CHECK(sp.yaw == doctest::Approx(1000 + kRcYawRateMax * 10).epsilon(0.001));
  for (int i = 0; i < 100; ++i) m.update(right.ch, s, t += 20, true, 1080, 2000, sp);  // 2 s more
  CHECK(sp.yaw >= -fc::kPiLsb);
  CHECK(sp.yaw <= fc::kPiLsb);
  CHECK(sp.yaw == doctest::Approx(1000 + kRcYawRateMax * 30 - 2 * fc::kPiLsb).epsilon(0.001));
  // A slow rate still turns: the remainder carries over.
  fc::RcSetpoint slow;
  slow.reset(fc::State{});
  const Sticks nudge = Sticks().set(kRcYaw, 1500 + kRcDeadbandUs + 1).set(kRcThrottle, 1500);
  slow.update(nudge.ch, s, 0, true, 1080, 2000, sp);
  for (int i = 1; i <= 500; ++i) slow.update(nudge.ch, s, 20u * i, true, 1080, 2000, sp);
  const float rate =
      static_cast<float>(fc::stick(nudge.ch[kRcYaw], fc::stick_scale(kRcYawRateMax)));
  CHECK(sp.yaw == doctest::Approx(rate * 10 * 10).epsilon(0.02));  // 10 s
}

TEST_CASE("RC position mode (AUX2 high): offsets from where it engaged, along the heading") {
  fc::RcSetpoint m;
  fc::State s = {};
  s.x = 300, s.y = -200;
  s.yaw = static_cast<int16_t>(fc::kHalfPiLsb);  // facing east
  m.reset(s);
  fc::Setpoint sp = {};
  Sticks st = Sticks().set(kRcAux2, 2000).set(kRcThrottle, 2000);
  m.update(st.ch, s, 0, true, 1080, 2000, sp);
  CHECK(sp.mode == Mode::position);
  CHECK(sp.x == 300);
  CHECK(sp.y == -200);
  CHECK(sp.z == -static_cast<int>(kRcAltMax));
  s.x = 5000;              // the vehicle moves: the anchor stays
  st.set(kRcPitch, 2000);  // full forward = 1 m along the heading (east = +y)
  m.update(st.ch, s, 20, true, 1080, 2000, sp);
  CHECK(sp.x == doctest::Approx(300).epsilon(0.005));
  CHECK(sp.y == doctest::Approx(-200 + kRcOffsetMax).epsilon(0.005));
  st.set(kRcPitch, 1500).set(kRcRoll, 1000);  // full left = 1 m north when facing east
  m.update(st.ch, s, 40, true, 1080, 2000, sp);
  CHECK(sp.x == doctest::Approx(300 + kRcOffsetMax).epsilon(0.005));
  CHECK(sp.y == doctest::Approx(-200).epsilon(0.005));
  // Back to attitude mode and into position mode again: the new anchor is the new position.
  st.set(kRcAux2, 1000).set(kRcRoll, 1500);
  m.update(st.ch, s, 60, true, 1080, 2000, sp);
  CHECK(sp.mode == Mode::attitude);
  st.set(kRcAux2, 2000);
  m.update(st.ch, s, 80, true, 1080, 2000, sp);
  CHECK(sp.x == 5000);
}

TEST_CASE("stabilizer: PPM edges -> RC channels, stick arming, RC flies the setpoint") {
  fc::Stabilizer st = make_stabilizer(Source::hil, SetpointSource::rc);
  PpmSignal sig;
  sig.now_ms = 1000;
  st.hil_state(hil_frame(2000), sig.now_ms);
  ppm(st, sig, arm_sticks());
  CHECK_FALSE(st.rc_live(sig.now_ms));
  ppm(st, sig, arm_sticks());  // completes the first frame
  CHECK(st.rc_live(sig.now_ms));
  CHECK(st.counters.rc_frames == 1);
  uint16_t ch[8];
  st.rc_channels(sig.now_ms, ch);
  CHECK(ch[kRcYaw] == 2000);
  const uint8_t live_bit = 1 << static_cast<uint8_t>(Flags::rc_live);
  CHECK((st.flags(sig.now_ms) & live_bit) != 0);
  // Held for arm_hold_ms (keeping the HIL state fresh) -> armed.
  while (!st.armed() && sig.now_ms < 3000) {
    st.hil_state(hil_frame(2000), sig.now_ms);
    ppm(st, sig, arm_sticks());
  }
  CHECK(st.armed());
  CHECK(sig.now_ms >= 1000 + kRcArmHoldMs);
  CHECK(sig.now_ms <= 1000 + kRcArmHoldMs + 3 * 23);
  // At arming the heading was the vehicle's; with the throttle low the yaw stick (still right,
  // in the frame that follows) does not turn it, and centred it holds it.
  const Sticks fly = Sticks().set(kRcThrottle, 1500).set(kRcRoll, 1750);
  const Sticks turn = Sticks(fly).set(kRcYaw, 2000);
  auto frame = [&](const Sticks& s) {
    st.hil_state(hil_frame(2000), sig.now_ms);
    ppm(st, sig, s);
  };
  frame(fly);
  frame(fly);
  CHECK(st.rc_setpoint().yaw == 2000);
  frame(turn);
  frame(fly);  // ends the turning frame: 22 ms of yaw_rate_max
  CHECK(st.rc_setpoint().yaw == doctest::Approx(2000 + kRcYawRateMax * 22 / 100).epsilon(0.01));
  st.hil_state(hil_frame(2000), sig.now_ms);
  st.run();
  CHECK(st.controller().target().z == -static_cast<int>(kRcAltMax / 2));
  CHECK(st.controller().target().roll > 0);
  // Stick disarm.
  while (st.armed() && sig.now_ms < 10000) {
    st.hil_state(hil_frame(2000), sig.now_ms);
    ppm(st, sig, disarm_sticks());
  }
  CHECK_FALSE(st.armed());
  CHECK(st.counters.failsafe_count == 0);
}

TEST_CASE("RC loss with RC flying: motors to minimum, disarm, failsafe; explicit re-arm") {
  fc::Stabilizer st = make_stabilizer(Source::hil, SetpointSource::rc);
  PpmSignal sig;
  sig.now_ms = 500;
  for (int i = 0; i < 3; ++i) ppm(st, sig, Sticks());
  st.hil_state(hil_frame(), sig.now_ms);
  REQUIRE(st.arm(sig.now_ms));
  st.hil_state(hil_frame(), sig.now_ms);
  st.run();
  CHECK(st.motors().us[0] > kMotorMinUs);
  // The receiver stops; HIL frames keep coming.
  const uint32_t last = sig.now_ms;
  for (uint32_t t = last; t <= last + kRcLossMs; ++t) {
    if (t % 8 == 0) st.hil_state(hil_frame(), t);
    st.rc_idle(t);  // as the board's tick does without edges
    st.tick(t);
  }
  CHECK(st.armed());  // exactly loss_ms: still fine
  st.tick(last + kRcLossMs + 1);
  CHECK_FALSE(st.armed());
  for (uint16_t m : st.motors().us) CHECK(m == kMotorMinUs);
  CHECK(st.counters.failsafe_count == 1);
  const uint8_t failsafe_bit = 1 << static_cast<uint8_t>(Flags::failsafe);
  CHECK((st.flags(last + kRcLossMs + 1) & failsafe_bit) != 0);
  // No RC: no arming, not even from the host.
  st.hil_state(hil_frame(), last + 300);
  CHECK_FALSE(st.arm(last + 300));
  // RC back: nothing re-arms by itself, but an explicit arm works.
  sig.now_ms = last + 400;
  sig.ticks = static_cast<uint16_t>(sig.ticks + 12345);  // the timer ran on meanwhile
  for (int i = 0; i < 5; ++i) {
    st.hil_state(hil_frame(), sig.now_ms);
    ppm(st, sig, Sticks().set(kRcAux1, 2000));  // the ARM switch was left high: no edge
  }
  CHECK_FALSE(st.armed());
  ppm(st, sig, Sticks());
  ppm(st, sig, Sticks().set(kRcAux1, 2000));
  ppm(st, sig, Sticks().set(kRcAux1, 2000));  // completes the frame with the switch up
  CHECK(st.armed());
  CHECK((st.flags(sig.now_ms) & failsafe_bit) == 0);
}

TEST_CASE("RC loss without RC flying: no failsafe (the host or the table fly)") {
  fc::Stabilizer st = make_stabilizer(Source::hil, SetpointSource::host);
  PpmSignal sig;
  for (int i = 0; i < 3; ++i) ppm(st, sig, Sticks());
  st.hil_state(hil_frame(), sig.now_ms);
  REQUIRE(st.arm(sig.now_ms));
  for (uint32_t t = sig.now_ms; t < sig.now_ms + 2 * kRcLossMs; t += 8) {
    st.hil_state(hil_frame(), t);
    st.tick(t);
  }
  CHECK(st.armed());
  CHECK(st.counters.failsafe_count == 0);
}

TEST_CASE("SET_RAW_RC sticks arm like the receiver's; RC flying needs live RC to arm") {
  fc::Stabilizer st = make_stabilizer(Source::hil, SetpointSource::rc);
  st.hil_state(hil_frame(), 0);
  CHECK_FALSE(st.arm(0));  // no RC at all
  uint32_t t = 0;
  for (; t <= kRcArmHoldMs + 100 && !st.armed(); t += 50) {
    st.hil_state(hil_frame(), t);
    rc_override(st, raw(arm_sticks()), t);
    st.tick(t);
  }
  CHECK(st.armed());
  // The override stream stops: RC lost after loss_ms -> failsafe.
  for (uint32_t u = t; u < t + kRcLossMs + 10; u += 8) {
    st.hil_state(hil_frame(), u);
    st.tick(u);
  }
  CHECK_FALSE(st.armed());
  CHECK(st.counters.failsafe_count == 1);
}

TEST_CASE("source onboard + RC: position mode flies level attitude mode, throttle = collective") {
  fc::Stabilizer st = make_stabilizer(Source::onboard, SetpointSource::rc);
  fc::State est = {};
  st.onboard_state(est, 0);
  const Sticks s = Sticks().set(kRcAux2, 2000).set(kRcThrottle, 1500).set(kRcPitch, 2000);
  for (int i = 0; i < 3; ++i) rc_override(st, raw(s), static_cast<uint32_t>(i * 20));
  CHECK(st.rc_setpoint().collective_us == fc::throttle_collective(1500, kMotorIdleUs, kMotorMaxUs));
  CHECK(st.mode() == Mode::attitude);
  REQUIRE(st.arm(40));
  st.onboard_state(est, 44);
  st.run();
  CHECK(st.control().uz == static_cast<int16_t>(st.rc_setpoint().collective_us));
  CHECK(st.controller().target().pitch == 0);  // position mode's stick offsets: not flown
  CHECK(st.controller().target().roll == 0);
}

TEST_CASE("a receiver appearing or vanishing under a SET_RAW_RC stream moves no switch") {
  fc::Stabilizer st = make_stabilizer(Source::hil, SetpointSource::host);
  PpmSignal sig;
  sig.now_ms = 1000;
  const SetRawRcIn sticks_only = {{1500, 1500, 1500, 1000, 0, 0, 0, 0}};  // AUX: the receiver's
  auto stream = [&](const Sticks& rx) {  // one PPM frame and one override, with HIL
    st.hil_state(hil_frame(), sig.now_ms);
    rc_override(st, sticks_only, sig.now_ms);
    ppm(st, sig, rx);
  };
  for (int i = 0; i < 5; ++i) {
    st.hil_state(hil_frame(), sig.now_ms);
    rc_override(st, sticks_only, sig.now_ms);
    st.tick(sig.now_ms += 20);
  }
  // The receiver appears with its ARM switch up: AUX1 goes from idle (1000) to 2000, no edge.
  for (int i = 0; i < 5; ++i) stream(Sticks().set(kRcAux1, 2000));
  CHECK_FALSE(st.armed());
  stream(Sticks());
  stream(Sticks().set(kRcAux1, 2000));
  stream(Sticks().set(kRcAux1, 2000));
  REQUIRE(st.armed());
  // The receiver vanishes; the overrides go on: AUX1 reads idle again, and that is no edge.
  uint16_t overrides = 0;
  for (uint32_t t = sig.now_ms, i = 0; t < sig.now_ms + 400; t += 8, ++i) {
    st.hil_state(hil_frame(), t);
    if (i % 5 == 0) {
      rc_override(st, sticks_only, t);
      ++overrides;
    }
    st.rc_idle(t);
    st.tick(t);
    uint16_t ch[8];
    st.rc_channels(t, ch);
    if (t > sig.now_ms + kRcLossMs) CHECK(ch[kRcAux1] == 1000);  // the receiver is gone
  }
  CHECK(overrides == 10);
  CHECK(st.rc_live(sig.now_ms + 400));
  CHECK(st.armed());
}
