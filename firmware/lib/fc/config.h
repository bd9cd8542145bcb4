// The persistent configuration and its EEPROM image:
//   [layout version][sys][gains][trajectory table][checksum]
// each section copied byte for byte (none has padding, whatever the target's struct layout),
// the checksum being MultiWii's 0x55 + sum of the preceding bytes. A corrupt image, one with
// out-of-range values, or one of another layout version loads the defaults from protocol.toml,
// and the ConfigStatus says which. Layout versions: 1 sys (12 B) + gains; 2 adds
// sys.setpoint_source and the trajectory table; 3 adds the MultiWii settings.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"
#include "trajectory.h"
#include "types.h"

namespace fc {

constexpr uint8_t kConfigVersion = 3;  // bump whenever the image layout changes

// MultiWii 2.4's settings a ground tool reads and writes (protocol.toml [multiwii]). The
// firmware flies with the ARM box's activation and the accelerometer zero; the rest is kept
// and read back only. 16-bit fields first: no padding on any target.
struct MultiWiiSettings {
  uint16_t box[proto::kBoxCount];  // BOX / SET_BOX activation bits, BOXNAMES order
  int16_t acc_zero[3];             // ACC_CALIBRATION's result, MPU-6050 chip counts
  int16_t acc_trim[2];             // ACC_TRIM roll, pitch
  uint16_t power_trigger, failsafe_throttle;  // MISC fields without a concept here
  int16_t mag_declination;
  uint8_t vbat_scale, vbat_warn1, vbat_warn2, vbat_crit;
  uint8_t pid_unflown[sizeof proto::kMwPidUnflown];  // PID bytes of the slots no loop flies
  proto::RcTuningOut rc_tuning;
  uint8_t servo_conf[sizeof(proto::ServoConfOut)];
};
static_assert(sizeof(MultiWiiSettings) ==
                  2 * proto::kBoxCount + 20 + sizeof proto::kMwPidUnflown +
                      sizeof(proto::RcTuningOut) + sizeof(proto::ServoConfOut),
              "MultiWiiSettings has no padding");

struct Config {
  proto::QhConfigOut sys;           // the QH_CONFIG fields, same layout
  Gains gains[proto::kLoopCount];   // indexed by proto::Loop
  TrajectoryTable trajectory;
  MultiWiiSettings mw;
};
static_assert(sizeof(Gains) == 5 * sizeof(float), "Gains has no padding");

constexpr uint16_t kConfigBodySize = sizeof(proto::QhConfigOut) + sizeof(Config::gains) +
                                     sizeof(TrajectoryTable) + sizeof(MultiWiiSettings);
constexpr uint16_t kConfigImageSize = kConfigBodySize + 2;

void config_defaults(Config& c);
void multiwii_defaults(MultiWiiSettings& mw);
bool sys_valid(const proto::QhConfigOut& s);   // QH_SET_CONFIG's range checks
bool gains_valid(uint8_t loop, const Gains& g);  // QH_SET_GAINS's: finite, >= 0, bounded
bool config_valid(const Config& c);
const proto::LoopDefaults& loop_defaults(uint8_t loop);

// The image a byte at a time, so the AVR writes and reads EEPROM without a buffer of its size:
// put(index, byte) for index 0..kConfigImageSize-1; get(index) -> byte.
template <class Put>
void config_write(const Config& c, Put put);
template <class Get>
proto::ConfigStatus config_read(Config& c, Get get);

// The same through a kConfigImageSize buffer.
void config_serialize(const Config& c, uint8_t* image);
proto::ConfigStatus config_deserialize(const uint8_t* image, Config& c);

// --- implementation ---

namespace detail {
struct Section {
  uint8_t* p;
  uint16_t n;
};
inline void sections(Config& c, Section (&s)[4]) {
  s[0] = Section{reinterpret_cast<uint8_t*>(&c.sys), sizeof c.sys};
  s[1] = Section{reinterpret_cast<uint8_t*>(c.gains), sizeof c.gains};
  s[2] = Section{reinterpret_cast<uint8_t*>(&c.trajectory), sizeof c.trajectory};
  s[3] = Section{reinterpret_cast<uint8_t*>(&c.mw), sizeof c.mw};
}
}  // namespace detail

template <class Put>
void config_write(const Config& c, Put put) {
  detail::Section s[4];
  detail::sections(const_cast<Config&>(c), s);  // read only
  uint8_t sum = static_cast<uint8_t>(0x55 + kConfigVersion);
  uint16_t at = 0;
  put(at++, kConfigVersion);
  for (const detail::Section& sec : s) {
    for (uint16_t i = 0; i < sec.n; ++i) {
      sum = static_cast<uint8_t>(sum + sec.p[i]);
      put(at++, sec.p[i]);
    }
  }
  put(at, sum);
}

template <class Get>
proto::ConfigStatus config_read(Config& c, Get get) {
  if (get(0) != kConfigVersion) {  // an erased cell reads 0xFF, never a layout version
    config_defaults(c);
    return get(0) == 0xFF ? proto::ConfigStatus::defaults_erased
                          : proto::ConfigStatus::defaults_old_layout;
  }
  detail::Section s[4];
  detail::sections(c, s);
  uint8_t sum = static_cast<uint8_t>(0x55 + kConfigVersion);
  uint16_t at = 1;
  for (const detail::Section& sec : s) {
    for (uint16_t i = 0; i < sec.n; ++i) {
      sec.p[i] = get(at++);
      sum = static_cast<uint8_t>(sum + sec.p[i]);
    }
  }
  if (sum != get(at) || !config_valid(c)) {  // a consistent image may still be corrupt
    config_defaults(c);
    return proto::ConfigStatus::defaults_bad_checksum;
  }
  return proto::ConfigStatus::loaded;
}

}  // namespace fc
