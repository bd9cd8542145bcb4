#include "msp_handler.h"

#include <string.h>

#include "fastmath.h"

namespace fc {
namespace {

using namespace proto;

constexpr uint8_t kMultiWiiVersion = 240;  // MultiWii 2.4
constexpr uint16_t kSensorAcc = 1;         // STATUS sensors bits: ACC 1, BARO 2, MAG 4
constexpr uint16_t kSensorBaro = 2;
// BOX: MultiWii's activation bits per box, three per AUX channel (low, middle, high): ARM is
// AUX1 high (rc_commands.h); HIL follows the link, not a switch.
constexpr uint16_t kBoxAux1High = 1 << 2;
static_assert(proto::kRcChannelCount == 8, "RC and SET_RAW_RC carry the [rc] channels");
constexpr float kRadToDeg = 180.0f / kPi;

template <class T>
T decode(const uint8_t* p) {
  T v;
  memcpy(&v, p, sizeof v);
  return v;
}

template <class T>
uint8_t reply(uint8_t* out, uint8_t cmd, const T& payload) {
  return msp_encode(out, '>', cmd, &payload, sizeof payload);
}

uint8_t ack(uint8_t* out, uint8_t cmd) { return msp_encode(out, '>', cmd, nullptr, 0); }
uint8_t refuse(uint8_t* out, uint8_t cmd) { return msp_encode(out, '!', cmd, nullptr, 0); }

uint8_t to_u8(float v) { return v >= 254.5f ? 255 : static_cast<uint8_t>(v + 0.5f); }

// A loop's gains as MultiWii's three PID bytes (gain = byte * msp_scale).
void pid_bytes(const Gains& g, const LoopDefaults& d, uint8_t* b) {
  b[0] = to_u8(g.kp / d.msp_scale[0]);
  b[1] = to_u8(g.ki / d.msp_scale[1]);
  b[2] = to_u8(g.kd / d.msp_scale[2]);
}

}  // namespace

uint8_t MspHandler::dispatch(const MspParser& port, MspParser::Result r, uint32_t now_ms,
                             uint8_t* out) {
  switch (r) {
    case MspParser::kFrame: return handle(port.cmd(), port.payload(), port.size(), now_ms, out);
    case MspParser::kBadCrc: ++fc_.counters.rx_bad_crc; break;
    case MspParser::kOversize: ++fc_.counters.rx_bad_size; break;
    case MspParser::kNone: break;
  }
  return 0;
}

uint8_t MspHandler::bad_value(uint8_t cmd, uint8_t* out) {
  ++fc_.counters.rx_bad_value;
  return refuse(out, cmd);
}

namespace {

// The requests the config lock refuses: every one that changes gains, config, the trajectory
// table or the EEPROM (starting and stopping a stored trajectory still works).
bool writes_config(uint8_t cmd, const uint8_t* payload) {
  switch (cmd) {
    case kMspSetPid: case kMspEepromWrite: case kMspQhSetGains: case kMspQhSetConfig:
    case kMspQhTrajSetPoint:
      return true;
    case kMspQhTrajCmd: {
      const TrajCmd c = static_cast<TrajCmd>(payload[0]);
      return c == TrajCmd::clear || c == TrajCmd::save;
    }
    default:
      return false;
  }
}

}  // namespace

// Unlocked, `on` sets the key it brings; locked, both modes need the board's key.
bool MspHandler::key_fits(const QhLockIn& in) {
  if (locked_) return in.key == key_;
  if (in.lock == static_cast<uint8_t>(Lock::on)) key_ = in.key;
  return true;
}

uint8_t MspHandler::lock(uint8_t cmd, const QhLockIn& in, uint32_t now_ms, uint8_t* out) {
  constexpr uint8_t kStatus = static_cast<uint8_t>(Lock::status);
  static_assert(static_cast<uint8_t>(Lock::off) < kStatus &&
                    static_cast<uint8_t>(Lock::on) < kStatus,
                "the modes that change the lock come before status");
  if (in.lock > kStatus) return bad_value(cmd, out);
  // the wait after a wrong key; wrapping-safe, and over once the clock passes it
  if (waiting_ && static_cast<int32_t>(now_ms - retry_at_ms_) >= 0) waiting_ = false;
  if (in.lock < kStatus) {
    if (in.key == 0 || in.key == 0xFFFFFFFFUL) return bad_value(cmd, out);  // no key
    if (fc_.armed() || waiting_) return refuse(out, cmd);
    if (!key_fits(in)) {
      if (bad_keys_ < 0xFFFF) ++bad_keys_;
      if (bad_streak_ < 16) ++bad_streak_;
      const uint32_t wait = static_cast<uint32_t>(kLockDelayMs) << (bad_streak_ - 1);
      retry_at_ms_ = now_ms + (wait < kLockDelayMaxMs ? wait : kLockDelayMaxMs);
      waiting_ = true;
      return refuse(out, cmd);
    }
    bad_streak_ = 0;
    locked_ = in.lock == static_cast<uint8_t>(Lock::on);
    board_.save_lock(locked_, key_);
  }
  const uint16_t wait_ms = waiting_ ? static_cast<uint16_t>(retry_at_ms_ - now_ms) : 0;
  const QhLockOut r = {locked_, fc_.counters.lock_refused, bad_keys_, wait_ms};
  return reply(out, cmd, r);
}

uint8_t MspHandler::handle(uint8_t cmd, const uint8_t* payload, uint8_t size, uint32_t now_ms,
                           uint8_t* out) {
  const int8_t want = request_size(cmd);
  if (want < 0) return refuse(out, cmd);
  const bool silent = cmd == kMspQhHilState || cmd == kMspSetRawRc;  // never answered
  if (size != want) {
    ++fc_.counters.rx_bad_size;
    return silent ? 0 : refuse(out, cmd);
  }
  if (locked_ && writes_config(cmd, payload)) {
    ++fc_.counters.lock_refused;
    return refuse(out, cmd);
  }
  const Config& cfg = fc_.config();
  const State& s = fc_.state();
  switch (cmd) {
    case kMspQhHilState:
      fc_.hil_state(decode<QhHilStateIn>(payload), now_ms);
      return 0;
    case kMspSetRawRc:
      fc_.rc_override(decode<SetRawRcIn>(payload), now_ms);
      return 0;
    case kMspIdent: {
      const IdentOut r = {kMultiWiiVersion, kMultitype, 0, 0};
      return reply(out, cmd, r);
    }
    case kMspStatus: {
      // Box bits in BOXNAMES order (ARM, HIL), the same as the first two telemetry flags.
      static_assert(static_cast<uint8_t>(Flags::armed) == 0 &&
                        static_cast<uint8_t>(Flags::hil_active) == 1, "BOXNAMES order");
      const uint8_t f = fc_.flags(now_ms);
      const uint32_t boxes = f & (1u << static_cast<uint8_t>(Flags::armed) |
                                  1u << static_cast<uint8_t>(Flags::hil_active));
      const uint16_t sensors = static_cast<uint16_t>((fc_.imu_present() ? kSensorAcc : 0) |
                                                     (fc_.baro_present() ? kSensorBaro : 0));
      const StatusOut r = {fc_.counters.loop_us, board_.i2c_errors(), sensors, boxes, 0};
      return reply(out, cmd, r);
    }
    case kMspRawImu: {
      RawImuOut r;
      board_.raw_imu(r);
      return reply(out, cmd, r);
    }
    case kMspMotor: {
      MotorOut r = {};
      for (uint8_t i = 0; i < 4; ++i) r.motor[i] = fc_.motors().us[i];
      return reply(out, cmd, r);
    }
    case kMspRc: {
      RcOut r;
      uint16_t ch[kRcChannelCount];
      fc_.rc_channels(now_ms, ch);
      memcpy(r.channel, ch, sizeof r.channel);
      return reply(out, cmd, r);
    }
    case kMspAttitude: {
      const float deg = kLsbAngle * kRadToDeg;
      const AttitudeOut r = {round16(s.roll * deg * 10.0f), round16(s.pitch * deg * 10.0f),
                             round16(s.yaw * deg)};
      return reply(out, cmd, r);
    }
    case kMspAltitude: {  // altitude = -z
      const AltitudeOut r = {round16(-s.z * kLsbPos * 100.0f), round16(-s.vz * kLsbVel * 100.0f)};
      return reply(out, cmd, r);
    }
    case kMspAnalog: {
      const AnalogOut r = {board_.vbat(), 0, 0, 0};  // no current sensing on this board
      return reply(out, cmd, r);
    }
    case kMspPid: {
      PidOut r = {};
      // pos_x and pos_y share slot 4: going backwards lets the lower-numbered loop show.
      for (uint8_t i = kLoopCount; i-- > 0;) {
        pid_bytes(cfg.gains[i], loop_defaults(i), &r.pid[3 * loop_defaults(i).msp_slot]);
      }
      return reply(out, cmd, r);
    }
    case kMspSetPid: {
      // A loop whose bytes are unchanged keeps its full-precision gains (set by QH_SET_GAINS):
      // MultiWiiConf writes all ten slots whenever it writes one.
      for (uint8_t i = 0; i < kLoopCount; ++i) {
        const LoopDefaults& d = loop_defaults(i);
        const uint8_t* b = payload + 3 * d.msp_slot;
        uint8_t current[3];
        pid_bytes(cfg.gains[i], d, current);
        if (memcmp(current, b, 3) == 0) continue;
        Gains g = cfg.gains[i];
        g.kp = b[0] * d.msp_scale[0];
        g.ki = b[1] * d.msp_scale[1];
        g.kd = b[2] * d.msp_scale[2];
        fc_.set_gains(i, g);  // u8 x msp_scale stays within gains_valid()
      }
      return ack(out, cmd);
    }
    case kMspBox: {
      const BoxOut r = {{kBoxAux1High, 0}};
      return reply(out, cmd, r);
    }
    case kMspBoxnames:
      return msp_encode(out, '>', cmd, kBoxnamesText, sizeof kBoxnamesText - 1);
    case kMspPidnames:
      return msp_encode(out, '>', cmd, kPidnamesText, sizeof kPidnamesText - 1);
    case kMspEepromWrite:
      if (fc_.armed()) return refuse(out, cmd);  // EEPROM writes stall the loop for milliseconds
      board_.save_config(cfg);
      return ack(out, cmd);
    case kMspDebug: {
      const uint32_t age = fc_.hil_age_ms(now_ms);
      const DebugOut r = {{static_cast<int16_t>(age > INT16_MAX ? INT16_MAX : age),
                           static_cast<int16_t>(fc_.counters.cycle_us),
                           static_cast<int16_t>(fc_.counters.cycle_max_us),
                           static_cast<int16_t>(fc_.counters.tx_dropped)}};
      return reply(out, cmd, r);
    }
    case kMspQhSetpoint:
      return fc_.set_setpoint(decode<QhSetpointIn>(payload)) ? ack(out, cmd) : bad_value(cmd, out);
    case kMspQhArm: {
      const QhArmIn in = decode<QhArmIn>(payload);
      if (in.arm > 1) return bad_value(cmd, out);
      if (in.arm == 0) {
        fc_.disarm();
      } else if (!fc_.arm(now_ms)) {
        return refuse(out, cmd);  // no fresh state
      }
      const QhArmOut r = {static_cast<uint8_t>(fc_.armed())};
      return reply(out, cmd, r);
    }
    case kMspQhGains: {
      const uint8_t loop = decode<QhGainsIn>(payload).loop;
      if (loop >= kLoopCount) return bad_value(cmd, out);
      const Gains& g = cfg.gains[loop];
      const QhGainsOut r = {loop, g.kp, g.ki, g.kd, g.i_limit, g.out_limit};
      return reply(out, cmd, r);
    }
    case kMspQhSetGains: {
      const QhSetGainsIn in = decode<QhSetGainsIn>(payload);
      const Gains g = {in.kp, in.ki, in.kd, in.i_limit, in.out_limit};
      return fc_.set_gains(in.loop, g) ? ack(out, cmd) : bad_value(cmd, out);
    }
    case kMspQhTelemetry: {
      const AttitudeTarget& t = fc_.controller().target();
      const Control& u = fc_.control();
      const Motors& m = fc_.motors();
      const Counters& c = fc_.counters;
      const QhTelemetryOut r = {fc_.flags(now_ms), cfg.sys.source, t.roll, t.pitch, t.yaw, t.z,
                                u.uy, u.up, u.ur, u.uz, {m.us[0], m.us[1], m.us[2], m.us[3]},
                                s.roll, s.pitch, s.yaw, s.z, c.cycle_us, c.cycle_max_us,
                                c.hil_frames, c.rx_bad_crc, c.rx_bad_size, c.rx_bad_value,
                                c.failsafe_count, c.last_seq, cfg.sys.setpoint_source,
                                c.rc_frames, c.rc_bad_frames, c.rx_timeout};
      return reply(out, cmd, r);
    }
    case kMspQhConfig:
      return reply(out, cmd, cfg.sys);
    case kMspQhSetConfig: {
      static_assert(sizeof(QhSetConfigIn) == sizeof(QhConfigOut),
                    "QH_CONFIG mirrors QH_SET_CONFIG");
      if (fc_.armed()) return refuse(out, cmd);
      return fc_.set_sys(decode<QhConfigOut>(payload)) ? ack(out, cmd) : bad_value(cmd, out);
    }
    case kMspQhTrajSetPoint: {
      const QhTrajSetPointIn in = decode<QhTrajSetPointIn>(payload);
      const Waypoint p = {in.t, in.x, in.y, in.z, in.yaw, in.interp};
      if (fc_.trajectory().running()) return refuse(out, cmd);
      return fc_.traj_set_point(in.index, p) ? ack(out, cmd) : bad_value(cmd, out);
    }
    case kMspQhTrajPoint: {
      const uint8_t i = decode<QhTrajPointIn>(payload).index;
      const TrajectoryTable& t = cfg.trajectory;
      if (i >= t.count) return bad_value(cmd, out);
      const Waypoint& p = t.point[i];
      const QhTrajPointOut r = {i, t.count, p.t, p.x, p.y, p.z, p.yaw, p.interp};
      return reply(out, cmd, r);
    }
    case kMspQhTrajCmd:
      switch (static_cast<TrajCmd>(decode<QhTrajCmdIn>(payload).cmd)) {
        case TrajCmd::status: break;
        case TrajCmd::start:
          if (!fc_.traj_start(now_ms)) return refuse(out, cmd);
          break;
        case TrajCmd::stop: fc_.traj_stop(now_ms); break;
        case TrajCmd::clear: fc_.traj_clear(now_ms); break;
        case TrajCmd::save:
          if (fc_.armed()) return refuse(out, cmd);  // as EEPROM_WRITE
          board_.save_config(cfg);
          break;
        default: return bad_value(cmd, out);
      }
      return traj_status(cmd, now_ms, out);
    case kMspQhLock:
      return lock(cmd, decode<QhLockIn>(payload), now_ms, out);
    case kMspQhBoardInfo: {
      const QhBoardInfoOut r = {board_.reset_cause(), static_cast<uint8_t>(fc_.config_status()),
                                kConfigVersion, board_.stack_free(), kTickHz,
                                board_.build_hash()};
      return reply(out, cmd, r);
    }
    case kMspQhBaro:
      return baro(cmd, out);
  }
  return refuse(out, cmd);
}

void Board::baro(QhBaroOut& out) { memset(&out, 0, sizeof out); }

// Out of line: the dispatcher's other paths (the HIL frames') keep their code as it was.
__attribute__((noinline)) uint8_t MspHandler::baro(uint8_t cmd, uint8_t* out) {
  QhBaroOut r;
  board_.baro(r);
  return reply(out, cmd, r);
}

uint8_t MspHandler::traj_status(uint8_t cmd, uint32_t now_ms, uint8_t* out) {
  const Trajectory& t = fc_.trajectory();
  const QhTrajCmdOut r = {static_cast<uint8_t>(t.state()), fc_.config().trajectory.count,
                          t.segment(), t.elapsed(now_ms)};
  return reply(out, cmd, r);
}

}  // namespace fc
