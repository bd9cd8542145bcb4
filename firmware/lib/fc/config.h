// The persistent configuration and its EEPROM image: two slots (protocol.toml [eeprom]), each
//   [commit byte = layout version][seq u16][body length u16][crc u16][sys][gains][trajectory][mw]
// each section copied byte for byte (none has padding, whatever the target's struct layout), the
// crc a CRC-16/CCITT over seq, length and body. A save goes to the slot not holding the image the
// board loaded (or last saved): it clears that slot's commit byte first and writes it last, so a
// save cut at any byte leaves that slot uncommitted and the other slot's image, the old one,
// loads. Of two valid slots the later sequence number loads. A slot that fails its crc or holds
// out-of-range values is corrupt; with none valid the defaults from protocol.toml load, and the
// ConfigStatus says which case it was. Layout versions: 1 sys (12 B) + gains; 2 adds
// sys.setpoint_source and the trajectory table; 3 the two slots (2 had one under an 8-bit sum);
// 4 adds the MultiWii settings.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"
#include "trajectory.h"
#include "types.h"

namespace fc {

constexpr uint8_t kConfigVersion = proto::kEepromConfigVersion;

// MultiWii 2.4's settings a ground tool reads and writes (protocol.toml [multiwii]). The
// firmware flies with the ARM box's activation and the accelerometer zero; the rest is kept
// and read back only. 16-bit fields first: no padding on any target.
struct MultiWiiSettings {
  uint16_t box[proto::kBoxCount];             // BOX / SET_BOX activation bits, BOXNAMES order
  int16_t acc_zero[3];                        // ACC_CALIBRATION's result, MPU-6050 chip counts
  int16_t acc_trim[2];                        // ACC_TRIM roll, pitch
  uint16_t power_trigger, failsafe_throttle;  // MISC fields without a concept here
  int16_t mag_declination;
  uint8_t vbat_scale, vbat_warn1, vbat_warn2, vbat_crit;
  uint8_t pid_unflown[sizeof proto::kMwPidUnflown];  // PID bytes of the slots no loop flies
  proto::RcTuningOut rc_tuning;
  uint8_t servo_conf[sizeof(proto::ServoConfOut)];
};
static_assert(sizeof(MultiWiiSettings) == 2 * proto::kBoxCount + 20 + sizeof proto::kMwPidUnflown +
                                              sizeof(proto::RcTuningOut) +
                                              sizeof(proto::ServoConfOut),
              "MultiWiiSettings has no padding");

struct Config {
  proto::QhConfigOut sys;          // the QH_CONFIG fields, same layout
  Gains gains[proto::kLoopCount];  // indexed by proto::Loop
  TrajectoryTable trajectory;
  MultiWiiSettings mw;
};
static_assert(sizeof(Gains) == 5 * sizeof(float), "Gains has no padding");

constexpr uint16_t kConfigBodySize = sizeof(proto::QhConfigOut) + sizeof(Config::gains) +
                                     sizeof(TrajectoryTable) + sizeof(MultiWiiSettings);
constexpr uint16_t kConfigImageSize = proto::kEepromSlotHeaderBytes + kConfigBodySize;  // a slot
constexpr uint16_t kConfigEepromSize = 2 * proto::kEepromSlotBytes;  // both slots' span
static_assert(kConfigImageSize <= proto::kEepromSlotBytes, "an image fits its slot");

// Where the image the board runs came from: the slot a save must not touch, its sequence number.
constexpr uint8_t kNoSlot = 0xFF;  // no valid slot: the defaults
struct ImageSlot {
  uint8_t slot = kNoSlot;
  uint16_t seq = 0;
};

void config_defaults(Config& c);
void multiwii_defaults(MultiWiiSettings& mw);
bool sys_valid(const proto::QhConfigOut& s);     // QH_SET_CONFIG's range checks
bool gains_valid(uint8_t loop, const Gains& g);  // QH_SET_GAINS's: finite, >= 0, bounded
bool config_valid(const Config& c);
const proto::LoopDefaults& loop_defaults(uint8_t loop);
uint16_t crc16(uint16_t crc, uint8_t byte);

// The EEPROM a byte at a time, so the AVR writes and reads it without a buffer of an image's
// size: put(address, byte), get(address) -> byte, addresses 0..kConfigEepromSize-1. config_save
// writes c into the slot `at` does not name, in commit order, and then names that slot in `at`.
template <class Put>
void config_save(const Config& c, Put put, ImageSlot& at);
template <class Get>
proto::ConfigStatus config_load(Config& c, Get get, ImageSlot& at);

// One slot through a kConfigImageSize buffer, committed with sequence number seq.
void config_serialize(const Config& c, uint8_t* image, uint16_t seq = 1);
proto::ConfigStatus config_deserialize(const uint8_t* image, Config& c);

// --- implementation ---

namespace detail {
struct Section {
  uint8_t* p;
  uint16_t n;
};
constexpr uint8_t kSections = 4;
inline void sections(Config& c, Section (&s)[kSections]) {
  s[0] = Section{reinterpret_cast<uint8_t*>(&c.sys), sizeof c.sys};
  s[1] = Section{reinterpret_cast<uint8_t*>(c.gains), sizeof c.gains};
  s[2] = Section{reinterpret_cast<uint8_t*>(&c.trajectory), sizeof c.trajectory};
  s[3] = Section{reinterpret_cast<uint8_t*>(&c.mw), sizeof c.mw};
}

constexpr uint8_t kErased = 0xFF;  // an erased cell: never a layout version
enum class SlotState : uint8_t { valid, empty, other_layout, corrupt };

// One slot's header and body, put(offset, byte) in commit order: the commit byte last.
template <class Put>
void slot_write(const Config& c, uint16_t seq, Put put) {
  Section s[kSections];
  sections(const_cast<Config&>(c), s);  // read only
  put(0, kErased);
  const uint8_t head[4] = {static_cast<uint8_t>(seq), static_cast<uint8_t>(seq >> 8),
                           static_cast<uint8_t>(kConfigBodySize),
                           static_cast<uint8_t>(kConfigBodySize >> 8)};
  uint16_t crc = proto::kEepromCrcInit;
  for (uint8_t b : head) crc = crc16(crc, b);
  uint16_t at = proto::kEepromSlotHeaderBytes;
  for (const Section& sec : s) {
    for (uint16_t i = 0; i < sec.n; ++i) {
      crc = crc16(crc, sec.p[i]);
      put(at++, sec.p[i]);
    }
  }
  for (uint8_t i = 0; i < 4; ++i) put(1 + i, head[i]);
  put(5, static_cast<uint8_t>(crc));
  put(6, static_cast<uint8_t>(crc >> 8));
  put(0, kConfigVersion);
}

// Reads a slot into c (whatever its state: c holds the defaults only if the caller loads them).
template <class Get>
SlotState slot_read(Config& c, Get get, uint16_t& seq) {
  const uint8_t version = get(0);
  if (version == kErased) return SlotState::empty;
  if (version != kConfigVersion) return SlotState::other_layout;
  uint16_t crc = proto::kEepromCrcInit;
  uint8_t head[4];
  for (uint8_t i = 0; i < 4; ++i) crc = crc16(crc, head[i] = get(1 + i));
  seq = static_cast<uint16_t>(head[0] | head[1] << 8);
  if ((head[2] | head[3] << 8) != kConfigBodySize) return SlotState::corrupt;
  Section s[kSections];
  sections(c, s);
  uint16_t at = proto::kEepromSlotHeaderBytes;
  for (const Section& sec : s) {
    for (uint16_t i = 0; i < sec.n; ++i) crc = crc16(crc, sec.p[i] = get(at++));
  }
  const uint16_t stored = static_cast<uint16_t>(get(5) | get(6) << 8);
  // a consistent image may still be corrupt
  return crc == stored && config_valid(c) ? SlotState::valid : SlotState::corrupt;
}

inline proto::ConfigStatus slot_status(SlotState s) {
  switch (s) {
    case SlotState::valid:
      return proto::ConfigStatus::loaded;
    case SlotState::empty:
      return proto::ConfigStatus::defaults_erased;
    case SlotState::other_layout:
      return proto::ConfigStatus::defaults_old_layout;
    default:
      return proto::ConfigStatus::defaults_bad_checksum;
  }
}
}  // namespace detail

template <class Put>
void config_save(const Config& c, Put put, ImageSlot& at) {
  const uint8_t slot = at.slot == 0 ? 1 : 0;
  const uint16_t seq = at.slot == kNoSlot ? 1 : static_cast<uint16_t>(at.seq + 1);
  const uint16_t base = slot * proto::kEepromSlotBytes;
  detail::slot_write(c, seq, [&](uint16_t i, uint8_t b) { put(base + i, b); });
  at.slot = slot;
  at.seq = seq;
}

template <class Get>
proto::ConfigStatus config_load(Config& c, Get get, ImageSlot& at) {
  detail::SlotState state[2];
  uint16_t seq[2] = {0, 0};
  for (uint8_t s = 0; s < 2; ++s) {
    const uint16_t base = s * proto::kEepromSlotBytes;
    state[s] = detail::slot_read(
        c, [&](uint16_t i) { return get(base + i); }, seq[s]);
  }
  const bool ok0 = state[0] == detail::SlotState::valid;
  const bool ok1 = state[1] == detail::SlotState::valid;
  if (!ok0 && !ok1) {
    config_defaults(c);
    at = ImageSlot{};
    // the worse of the two says what happened
    return detail::slot_status(state[0] > state[1] ? state[0] : state[1]);
  }
  // sequence numbers wrap: the later one is at most half the range ahead
  const uint8_t pick = ok0 && ok1 ? (static_cast<int16_t>(seq[1] - seq[0]) > 0 ? 1 : 0) : ok1;
  const uint16_t base = pick * proto::kEepromSlotBytes;
  detail::slot_read(
      c, [&](uint16_t i) { return get(base + i); }, seq[pick]);
  at.slot = pick;
  at.seq = seq[pick];
  return state[1 - pick] == detail::SlotState::corrupt ? proto::ConfigStatus::loaded_slot_corrupt
                                                       : proto::ConfigStatus::loaded;
}

}  // namespace fc
