#include "config.h"

#include <string.h>

namespace fc {
namespace {

// Limits that keep every pulse inside the ESC's range and the 400 Hz period (2500 us).
constexpr uint16_t kPulseFloorUs = 800, kPulseCeilUs = 2200;
// The link must be allowed to miss a couple of 8 ms frames; a 10 s failsafe is no failsafe.
constexpr uint16_t kFailsafeMinMs = 20, kFailsafeMaxMs = 10000;

bool in_range(float v, float hi) { return v >= 0.0f && v <= hi; }  // false for NaN

}  // namespace

const proto::LoopDefaults& loop_defaults(uint8_t loop) { return proto::kLoopDefaults[loop]; }

void config_defaults(Config& c) {
  c.sys.failsafe_ms = proto::kFailsafeMs;
  c.sys.source = static_cast<uint8_t>(proto::Source::hil);
  c.sys.telemetry_uart = proto::kTelemetryUart;
  c.sys.motor_min_us = proto::kMotorMinUs;
  c.sys.motor_idle_us = proto::kMotorIdleUs;
  c.sys.motor_max_us = proto::kMotorMaxUs;
  c.sys.hover_us = proto::kHoverUs;
  c.sys.setpoint_source = static_cast<uint8_t>(proto::SetpointSource::host);
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) {
    const proto::LoopDefaults& d = proto::kLoopDefaults[i];
    c.gains[i] = Gains{d.kp, d.ki, d.kd, d.i_limit, d.out_limit};
  }
  memset(&c.trajectory, 0, sizeof c.trajectory);  // empty table
  multiwii_defaults(c.mw);
}

void multiwii_defaults(MultiWiiSettings& mw) {
  memset(&mw, 0, sizeof mw);  // no zero offset, no trim; MISC's fields 0 as in 2.4's build
  for (uint8_t i = 0; i < proto::kBoxCount; ++i) mw.box[i] = proto::kMwBoxActivate[i];
  memcpy(mw.pid_unflown, proto::kMwPidUnflown, sizeof mw.pid_unflown);
  memcpy(&mw.rc_tuning, proto::kMwRcTuning, sizeof mw.rc_tuning);
  static_assert(sizeof proto::kMwRcTuning == sizeof(proto::RcTuningOut), "RC_TUNING's bytes");
  // 8 servos x (min, max, middle: u16 little-endian; rate u8)
  for (uint8_t i = 0; i < sizeof mw.servo_conf; i += 7) {
    for (uint8_t k = 0; k < 3; ++k) {
      mw.servo_conf[i + 2 * k] = static_cast<uint8_t>(proto::kMwServoConf[k]);
      mw.servo_conf[i + 2 * k + 1] = static_cast<uint8_t>(proto::kMwServoConf[k] >> 8);
    }
    mw.servo_conf[i + 6] = static_cast<uint8_t>(proto::kMwServoConf[3]);
  }
}

bool sys_valid(const proto::QhConfigOut& s) {
  return s.failsafe_ms >= kFailsafeMinMs && s.failsafe_ms <= kFailsafeMaxMs &&
         s.source <= static_cast<uint8_t>(proto::Source::onboard) && s.telemetry_uart <= 3 &&
         s.motor_min_us >= kPulseFloorUs && s.motor_min_us <= s.motor_idle_us &&
         s.motor_idle_us <= s.hover_us && s.hover_us <= s.motor_max_us &&
         s.motor_idle_us < s.motor_max_us && s.motor_max_us <= kPulseCeilUs &&
         s.setpoint_source <= static_cast<uint8_t>(proto::SetpointSource::trajectory);
}

bool gains_valid(uint8_t loop, const Gains& g) {
  if (loop >= proto::kLoopCount) return false;
  // The position loops output a tilt in rad (protocol.toml output_unit), the others us.
  const float out_max = loop >= proto::kLoopPosX ? proto::kLimitMaxRad : proto::kLimitMaxUs;
  return in_range(g.kp, proto::kGainMax) && in_range(g.ki, proto::kGainMax) &&
         in_range(g.kd, proto::kGainMax) && in_range(g.i_limit, out_max) &&
         in_range(g.out_limit, out_max);
}

bool config_valid(const Config& c) {
  if (!sys_valid(c.sys) || !table_valid(c.trajectory)) return false;
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) {
    if (!gains_valid(i, c.gains[i])) return false;
  }
  return true;
}

uint16_t crc16(uint16_t crc, uint8_t byte) {
  crc = static_cast<uint16_t>(crc ^ byte << 8);
  for (uint8_t i = 0; i < 8; ++i) {
    crc = crc & 0x8000 ? static_cast<uint16_t>(crc << 1 ^ proto::kEepromCrcPoly)
                       : static_cast<uint16_t>(crc << 1);
  }
  return crc;
}

void config_serialize(const Config& c, uint8_t* image, uint16_t seq) {
  detail::slot_write(c, seq, [image](uint16_t i, uint8_t b) { image[i] = b; });
}

proto::ConfigStatus config_deserialize(const uint8_t* image, Config& c) {
  uint16_t seq;
  const proto::ConfigStatus s = detail::slot_status(detail::slot_read(
      c, [image](uint16_t i) { return image[i]; }, seq));
  if (s != proto::ConfigStatus::loaded) config_defaults(c);
  return s;
}

}  // namespace fc
