// MultiWii 2.4's settings a ground tool reads and writes (BOX, RC_TUNING, MISC, servos, trims,
// accelerometer calibration, RESET_CONF, SET_HEAD): kept in the config's MultiWii section.
#include <string.h>

#include "msp_handler.h"
#include "msp_reply.h"

namespace fc {

using namespace proto;
using namespace msp_reply;

// MultiWii 2.4's settings and the commands that act on them. Out of line, like baro(): the
// dispatcher's hot path (the HIL frame's) keeps its code and its registers.
__attribute__((noinline)) uint8_t MspHandler::settings(uint8_t cmd, const uint8_t* payload,
                                                       uint32_t now_ms, uint8_t* out) {
  const Config& cfg = fc_.config();
  switch (cmd) {
    case kMspBox: {
      BoxOut r;
      memcpy(r.box, cfg.mw.box, sizeof r.box);
      return reply(out, cmd, r);
    }
    case kMspSetBox:
      memcpy(fc_.multiwii().box, payload, sizeof(SetBoxIn));
      return ack(out, cmd);
    case kMspBoxids: {
      BoxidsOut r;
      memcpy(r.id, kMwBoxIds, sizeof r.id);
      return reply(out, cmd, r);
    }
    case kMspServo: {
      ServoOut r;
      memcpy(r.servo, kMwServoUs, sizeof r.servo);
      return reply(out, cmd, r);
    }
    case kMspServoConf:
      return msp_encode(out, '>', cmd, cfg.mw.servo_conf, sizeof cfg.mw.servo_conf);
    case kMspSetServoConf:
      memcpy(fc_.multiwii().servo_conf, payload, sizeof(SetServoConfIn));
      return ack(out, cmd);
    case kMspRcTuning:
      return reply(out, cmd, cfg.mw.rc_tuning);
    case kMspSetRcTuning:
      memcpy(&fc_.multiwii().rc_tuning, payload, sizeof(SetRcTuningIn));
      return ack(out, cmd);
    case kMspMisc:
      return misc(cmd, out);
    case kMspSetMisc:
      return set_misc(cmd, decode<SetMiscIn>(payload), out);
    case kMspMotorPins: {
      MotorPinsOut r;
      memset(r.pin, 0, sizeof r.pin);  // the outputs a quad does not drive
      memcpy(r.pin, kMotorPins, sizeof kMotorPins);
      return reply(out, cmd, r);
    }
    case kMspAccTrim: {
      AccTrimOut r;
      r.roll = cfg.mw.acc_trim[0];
      r.pitch = cfg.mw.acc_trim[1];
      return reply(out, cmd, r);
    }
    case kMspSetAccTrim: {
      const SetAccTrimIn in = decode<SetAccTrimIn>(payload);
      fc_.multiwii().acc_trim[0] = in.roll;
      fc_.multiwii().acc_trim[1] = in.pitch;
      return ack(out, cmd);
    }
    case kMspAccCalibration:  // as EEPROM_WRITE: a disarmed board only
      if (fc_.armed()) return refuse(out, cmd);
      fc_.start_acc_calibration();
      return ack(out, cmd);
    case kMspResetConf:
      if (!fc_.reset_config(now_ms)) return refuse(out, cmd);  // armed
      board_.save_config(cfg);
      return ack(out, cmd);
    case kMspSetHead:
      fc_.set_heading(decode<SetHeadIn>(payload).heading);
      return ack(out, cmd);
  }
  return refuse(out, cmd);
}

void Board::baro(QhBaroOut& out) { memset(&out, 0, sizeof out); }

// MISC: the throttle limits are the board's own pulses (min_throttle = the armed idle); the
// fields it has no concept of are kept as SET_MISC sent them; no permanent log (2.4's default).
uint8_t MspHandler::misc(uint8_t cmd, uint8_t* out) {
  const Config& c = fc_.config();
  MiscOut r;
  r.power_trigger = c.mw.power_trigger;
  r.min_throttle = c.sys.motor_idle_us;
  r.max_throttle = c.sys.motor_max_us;
  r.min_command = c.sys.motor_min_us;
  r.failsafe_throttle = c.mw.failsafe_throttle;
  r.arm_count = 0;
  r.lifetime = 0;
  r.mag_declination = c.mw.mag_declination;
  r.vbat_scale = c.mw.vbat_scale;
  r.vbat_warn1 = c.mw.vbat_warn1;
  r.vbat_warn2 = c.mw.vbat_warn2;
  r.vbat_crit = c.mw.vbat_crit;
  return reply(out, cmd, r);
}

// SET_MISC: min_throttle sets motor_idle_us (QH_SET_CONFIG's checks; a change refused while
// armed); max_throttle and min_command are 2.4's compile-time constants, not set here either.
uint8_t MspHandler::set_misc(uint8_t cmd, const SetMiscIn& in, uint8_t* out) {
  QhConfigOut sys = fc_.config().sys;
  if (in.min_throttle != sys.motor_idle_us) {
    sys.motor_idle_us = in.min_throttle;
    if (!fc_.set_sys(sys)) return fc_.armed() ? refuse(out, cmd) : bad_value(cmd, out);
  }
  MultiWiiSettings& mw = fc_.multiwii();
  mw.power_trigger = in.power_trigger;
  mw.failsafe_throttle = in.failsafe_throttle;
  mw.mag_declination = in.mag_declination;
  mw.vbat_scale = in.vbat_scale;
  mw.vbat_warn1 = in.vbat_warn1;
  mw.vbat_warn2 = in.vbat_warn2;
  mw.vbat_crit = in.vbat_crit;
  return ack(out, cmd);
}

}  // namespace fc
