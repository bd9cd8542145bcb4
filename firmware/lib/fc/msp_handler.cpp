#include "msp_handler.h"

#include <string.h>

#include "fastmath.h"
#include "msp_reply.h"

namespace fc {
namespace {

using namespace proto;
using namespace msp_reply;

constexpr uint8_t kMultiWiiVersion = 240;  // MultiWii 2.4
constexpr uint16_t kSensorAcc = 1;         // STATUS sensors bits: ACC 1, BARO 2, MAG 4
constexpr uint16_t kSensorBaro = 2;
static_assert(proto::kRcChannelCount == 8, "RC and SET_RAW_RC carry the [rc] channels");
constexpr float kRadToDeg = 180.0f / kPi;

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
    case MspParser::kFrame:
      return handle(port.cmd(), port.payload(), port.size(), now_ms, out);
    case MspParser::kBadCrc:
      ++fc_.counters.rx_bad_crc;
      break;
    case MspParser::kOversize:
      ++fc_.counters.rx_bad_size;
      break;
    case MspParser::kNone:
      break;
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
    case kMspSetPid:
    case kMspEepromWrite:
    case kMspQhSetGains:
    case kMspQhSetConfig:
    case kMspQhTrajSetPoint:
    case kMspSetBox:
    case kMspSetRcTuning:
    case kMspAccCalibration:
    case kMspSetMisc:
    case kMspResetConf:
    case kMspSetServoConf:
    case kMspSetAccTrim:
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

uint8_t MspHandler::handle(uint8_t cmd, const uint8_t* payload, uint8_t size, uint32_t now_ms,
                           uint8_t* out) {
  const int8_t want = request_size(cmd);
  if (want < 0) return refuse(out, cmd);
  // As MultiWii 2.4: a read ignores its payload and SET_RAW_RC carries 4 channels or more
  // (those past the [rc] channels ignored). A write of another size is refused rather than
  // read past its end, as 2.4 would.
  const bool size_ok =
      cmd == kMspSetRawRc ? size >= 2 * kRcMinChannels && size % 2 == 0 : want == 0 || size == want;
  if (!size_ok) {
    ++fc_.counters.rx_bad_size;
    return replies(cmd) ? refuse(out, cmd) : 0;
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
      fc_.rc_override(payload, size / 2, now_ms);
      return 0;
    case kMspIdent: {
      IdentOut r;
      r.version = kMultiWiiVersion;
      r.multitype = kMultitype;
      r.msp_version = 0;
      r.capability = 0;
      return reply(out, cmd, r);
    }
    case kMspStatus: {
      // Box bits in BOXNAMES order (ARM, HIL), the same as the first two telemetry flags.
      static_assert(
          static_cast<uint8_t>(Flags::armed) == 0 && static_cast<uint8_t>(Flags::hil_active) == 1,
          "BOXNAMES order");
      const uint8_t f = fc_.flags(now_ms);
      const uint32_t boxes = f & (1u << static_cast<uint8_t>(Flags::armed) |
                                  1u << static_cast<uint8_t>(Flags::hil_active));
      const uint16_t sensors = static_cast<uint16_t>((fc_.imu_present() ? kSensorAcc : 0) |
                                                     (fc_.baro_present() ? kSensorBaro : 0));
      StatusOut r;
      r.cycle_time = fc_.counters.loop_us;
      r.i2c_errors = board_.i2c_errors();
      r.sensors = sensors;
      r.flags = boxes;
      r.profile = 0;
      return reply(out, cmd, r);
    }
    case kMspRawImu: {
      RawImuOut r;
      board_.raw_imu(r);
      return reply(out, cmd, r);
    }
    case kMspMotor: {
      MotorOut r;
      memset(r.motor, 0, sizeof r.motor);  // motors 5-8: none on a quad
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
      AttitudeOut r;
      r.roll = round16(s.roll * deg * 10.0f);
      r.pitch = round16(s.pitch * deg * 10.0f);
      r.heading = round16(s.yaw * deg);
      return reply(out, cmd, r);
    }
    case kMspAltitude: {  // altitude = -z: the streamed state's, else the barometer's estimate
      const bool baro = fc_.baro_present() && !fc_.hil_streaming(now_ms);
      const int16_t z = baro ? fc_.baro_z() : s.z, vz = baro ? fc_.baro_vz() : s.vz;
      AltitudeOut r;
      r.altitude = round16(-z * kLsbPos * 100.0f);
      r.vario = round16(-vz * kLsbVel * 100.0f);
      return reply(out, cmd, r);
    }
    case kMspAnalog: {
      AnalogOut r;
      r.vbat = board_.vbat();
      r.power_meter_sum = r.rssi = r.amperage = 0;  // no current sensing on this board
      return reply(out, cmd, r);
    }
    case kMspPid: {
      PidOut r;
      // pos_x and pos_y share slot 4: going backwards lets the lower-numbered loop show.
      for (uint8_t i = kLoopCount; i-- > 0;) {
        pid_bytes(cfg.gains[i], loop_defaults(i), &r.pid[3 * loop_defaults(i).msp_slot]);
      }
      for (uint8_t slot = 0; slot < kPidSlots; ++slot) {
        const uint8_t k = kPidSlotUnflown[slot];
        if (k != 255) memcpy(&r.pid[3 * slot], &cfg.mw.pid_unflown[3 * k], 3);
      }
      return reply(out, cmd, r);
    }
    case kMspSetPid: {
      for (uint8_t slot = 0; slot < kPidSlots; ++slot) {  // kept as sent, read back by PID
        const uint8_t k = kPidSlotUnflown[slot];
        if (k != 255) memcpy(&fc_.multiwii().pid_unflown[3 * k], payload + 3 * slot, 3);
      }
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
    case kMspBox:
    case kMspSetBox:
    case kMspBoxids:
    case kMspServo:
    case kMspServoConf:
    case kMspSetServoConf:
    case kMspRcTuning:
    case kMspSetRcTuning:
    case kMspMisc:
    case kMspSetMisc:
    case kMspMotorPins:
    case kMspAccTrim:
    case kMspSetAccTrim:
    case kMspAccCalibration:
    case kMspResetConf:
    case kMspSetHead:
      return settings(cmd, payload, now_ms, out);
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
      DebugOut r;
      r.debug[0] = static_cast<int16_t>(age > INT16_MAX ? INT16_MAX : age);
      r.debug[1] = static_cast<int16_t>(fc_.counters.cycle_us);
      r.debug[2] = static_cast<int16_t>(fc_.counters.cycle_max_us);
      r.debug[3] = static_cast<int16_t>(fc_.counters.tx_dropped);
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
      QhArmOut r;
      r.armed = fc_.armed();
      return reply(out, cmd, r);
    }
    case kMspQhGains: {
      const uint8_t loop = decode<QhGainsIn>(payload).loop;
      if (loop >= kLoopCount) return bad_value(cmd, out);
      const Gains& g = cfg.gains[loop];
      QhGainsOut r;
      r.loop = loop;
      r.kp = g.kp;
      r.ki = g.ki;
      r.kd = g.kd;
      r.i_limit = g.i_limit;
      r.out_limit = g.out_limit;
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
      QhTelemetryOut r;
      r.flags = fc_.flags(now_ms);
      r.source = cfg.sys.source;
      r.roll_sp = t.roll;
      r.pitch_sp = t.pitch;
      r.yaw_sp = t.yaw;
      r.z_sp = t.z;
      r.uy = u.uy;
      r.up = u.up;
      r.ur = u.ur;
      r.uz = u.uz;
      memcpy(r.motor, m.us, sizeof r.motor);
      r.roll = s.roll;
      r.pitch = s.pitch;
      r.yaw = s.yaw;
      r.z = s.z;
      r.cycle_us = c.cycle_us;
      r.cycle_max_us = c.cycle_max_us;
      r.hil_frames = c.hil_frames;
      r.rx_bad_crc = c.rx_bad_crc;
      r.rx_bad_size = c.rx_bad_size;
      r.rx_bad_value = c.rx_bad_value;
      r.failsafe_count = c.failsafe_count;
      r.last_seq = c.last_seq;
      r.setpoint_source = cfg.sys.setpoint_source;
      r.rc_frames = c.rc_frames;
      r.rc_bad_frames = c.rc_bad_frames;
      r.rx_timeout = c.rx_timeout;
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
      QhTrajPointOut r;
      r.index = i;
      r.count = t.count;
      r.t = p.t;
      r.x = p.x;
      r.y = p.y;
      r.z = p.z;
      r.yaw = p.yaw;
      r.interp = p.interp;
      return reply(out, cmd, r);
    }
    case kMspQhTrajCmd:
      switch (static_cast<TrajCmd>(decode<QhTrajCmdIn>(payload).cmd)) {
        case TrajCmd::status:
          break;
        case TrajCmd::start:
          if (!fc_.traj_start(now_ms)) return refuse(out, cmd);
          break;
        case TrajCmd::stop:
          fc_.traj_stop(now_ms);
          break;
        case TrajCmd::clear:
          fc_.traj_clear(now_ms);
          break;
        case TrajCmd::save:
          if (fc_.armed()) return refuse(out, cmd);  // as EEPROM_WRITE
          board_.save_config(cfg);
          break;
        default:
          return bad_value(cmd, out);
      }
      return traj_status(cmd, now_ms, out);
    case kMspQhLock:
      return lock(cmd, decode<QhLockIn>(payload), now_ms, out);
    case kMspQhBoardInfo: {
      QhBoardInfoOut r;
      r.reset_cause = board_.reset_cause();
      r.config_status = static_cast<uint8_t>(fc_.config_status());
      r.config_version = kConfigVersion;
      r.stack_free = board_.stack_free();
      r.tick_hz = kTickHz;
      r.build_hash = board_.build_hash();
      return reply(out, cmd, r);
    }
    case kMspQhBaro:
      return baro(cmd, out);
  }
  return refuse(out, cmd);
}

// Out of line: the dispatcher's other paths (the HIL frames') keep their code as it was.
__attribute__((noinline)) uint8_t MspHandler::baro(uint8_t cmd, uint8_t* out) {
  QhBaroOut r;
  board_.baro(r);
  return reply(out, cmd, r);
}

uint8_t MspHandler::traj_status(uint8_t cmd, uint32_t now_ms, uint8_t* out) {
  const Trajectory& t = fc_.trajectory();
  QhTrajCmdOut r;
  r.state = static_cast<uint8_t>(t.state());
  r.count = fc_.config().trajectory.count;
  r.segment = t.segment();
  r.elapsed = t.elapsed(now_ms);
  return reply(out, cmd, r);
}

}  // namespace fc
