// EEPROM image: round trip, CRC, old layout, range checks; the two slots and torn saves.
#include <doctest.h>
#include <math.h>
#include <string.h>

#include <vector>

#include "config.h"

using fc::Config;
using proto::ConfigStatus;

namespace {

Config defaults() {
  Config c;
  fc::config_defaults(c);
  return c;
}

// Section by section: Config itself may have padding on the host.
bool same(const Config& a, const Config& b) {
  return memcmp(&a.sys, &b.sys, sizeof a.sys) == 0 &&
         memcmp(a.gains, b.gains, sizeof a.gains) == 0 &&
         memcmp(&a.trajectory, &b.trajectory, sizeof a.trajectory) == 0;
}

}  // namespace

TEST_CASE("defaults come from protocol.toml and pass their own checks") {
  const Config c = defaults();
  CHECK(c.sys.failsafe_ms == proto::kFailsafeMs);
  CHECK(c.sys.hover_us == proto::kHoverUs);
  CHECK(c.sys.telemetry_uart == proto::kTelemetryUart);
  CHECK(c.gains[proto::kLoopYaw].kd == proto::kLoopDefaults[proto::kLoopYaw].kd);
  CHECK(fc::sys_valid(c.sys));
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) CHECK(fc::gains_valid(i, c.gains[i]));
}

TEST_CASE("serialize then deserialize gives the same config") {
  Config c = defaults();
  c.sys.failsafe_ms = 250;
  c.gains[proto::kLoopPitch].kp = 123.456f;
  uint8_t image[fc::kConfigImageSize];
  fc::config_serialize(c, image);
  CHECK(image[0] == fc::kConfigVersion);
  Config out;
  CHECK(fc::config_deserialize(image, out) == ConfigStatus::loaded);
  CHECK(same(out, c));
}

TEST_CASE("any flipped byte is a bad checksum and loads the defaults") {
  Config c = defaults();
  c.gains[proto::kLoopRoll].kp = 150.0f;
  uint8_t image[fc::kConfigImageSize];
  fc::config_serialize(c, image);
  for (uint16_t i = 1; i < fc::kConfigImageSize; ++i) {
    uint8_t bad[fc::kConfigImageSize];
    memcpy(bad, image, sizeof bad);
    bad[i] ^= 0x01;
    Config out;
    CHECK(fc::config_deserialize(bad, out) == ConfigStatus::defaults_bad_checksum);
    CHECK(same(out, defaults()));
  }
}

TEST_CASE("another layout version, or an erased EEPROM, loads the defaults and says which") {
  uint8_t image[fc::kConfigImageSize];
  fc::config_serialize(defaults(), image);
  image[0] = fc::kConfigVersion - 1;
  Config out;
  CHECK(fc::config_deserialize(image, out) == ConfigStatus::defaults_old_layout);
  memset(image, 0xFF, sizeof image);
  CHECK(fc::config_deserialize(image, out) == ConfigStatus::defaults_erased);
  CHECK(same(out, defaults()));
}

TEST_CASE("a checksum-consistent image with out-of-range values is not loaded") {
  Config c = defaults();
  c.sys.motor_max_us = 3000;
  uint8_t image[fc::kConfigImageSize];
  fc::config_serialize(c, image);
  Config out;
  CHECK(fc::config_deserialize(image, out) == ConfigStatus::defaults_bad_checksum);
  CHECK(same(out, defaults()));
}

TEST_CASE("system range checks") {
  const proto::QhConfigOut ok = defaults().sys;
  auto with = [&](void (*edit)(proto::QhConfigOut&)) {
    proto::QhConfigOut s = ok;
    edit(s);
    return fc::sys_valid(s);
  };
  CHECK(with([](proto::QhConfigOut& s) { s.failsafe_ms = 20; }));
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.failsafe_ms = 5; }));
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.failsafe_ms = 60000; }));
  CHECK(with([](proto::QhConfigOut& s) { s.source = 2; }));
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.source = 3; }));
  CHECK(with([](proto::QhConfigOut& s) { s.telemetry_uart = 0; }));
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.telemetry_uart = 4; }));
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.motor_min_us = 1100; }));  // above idle
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.hover_us = 1050; }));      // below idle
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.hover_us = 2100; }));      // above max
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.motor_max_us = 2400; }));
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.motor_min_us = 500; }));
}

TEST_CASE("gain checks: finite, non-negative, outputs within the int16 paths") {
  const fc::Gains ok = defaults().gains[proto::kLoopRoll];
  CHECK(fc::gains_valid(proto::kLoopRoll, ok));
  CHECK_FALSE(fc::gains_valid(proto::kLoopCount, ok));
  fc::Gains g = ok;
  g.kp = NAN;
  CHECK_FALSE(fc::gains_valid(0, g));
  g = ok;
  g.ki = INFINITY;
  CHECK_FALSE(fc::gains_valid(0, g));
  g = ok;
  g.kd = -1.0f;
  CHECK_FALSE(fc::gains_valid(0, g));
  g = ok;
  g.out_limit = 1001.0f;
  CHECK_FALSE(fc::gains_valid(0, g));
  g = defaults().gains[proto::kLoopPosX];
  CHECK(fc::gains_valid(proto::kLoopPosX, g));
  g.out_limit = 2.0f;  // a 2 rad tilt
  CHECK_FALSE(fc::gains_valid(proto::kLoopPosX, g));
}

namespace {

struct Write {
  uint16_t at;
  uint8_t b;
};

// A config that differs from the defaults in one gain, to tell images apart.
Config with_kp(float kp) {
  Config c = defaults();
  c.gains[proto::kLoopPitch].kp = kp;
  return c;
}

std::vector<Write> save_writes(const Config& c, fc::ImageSlot& at) {
  std::vector<Write> w;
  fc::config_save(
      c,
      [&](uint16_t i, uint8_t b) {
        w.push_back(Write{i, b});
      },
      at);
  return w;
}

ConfigStatus load(const std::vector<uint8_t>& eeprom, Config& out, fc::ImageSlot& at) {
  return fc::config_load(
      out, [&](uint16_t i) { return eeprom[i]; }, at);
}

void apply(std::vector<uint8_t>& eeprom, const std::vector<Write>& w, size_t n) {
  for (size_t i = 0; i < n; ++i) eeprom[w[i].at] = w[i].b;
}

void save_into(std::vector<uint8_t>& eeprom, const Config& c, fc::ImageSlot& at) {
  const std::vector<Write> w = save_writes(c, at);
  apply(eeprom, w, w.size());
}

}  // namespace

TEST_CASE("CRC-16/CCITT-FALSE check value") {
  uint16_t crc = proto::kEepromCrcInit;
  for (const char* p = "123456789"; *p; ++p) crc = fc::crc16(crc, static_cast<uint8_t>(*p));
  CHECK(crc == 0x29B1);
}

TEST_CASE("a save cut after any byte leaves the old image or, once committed, the new one") {
  std::vector<uint8_t> eeprom(fc::kConfigEepromSize, 0xFF);
  fc::ImageSlot at;
  const Config images[] = {with_kp(101.0f), with_kp(102.0f), with_kp(103.0f), with_kp(104.0f)};
  for (uint8_t n = 0; n < 4; ++n) {  // the first save, then saves into either slot
    fc::ImageSlot before = at;
    const std::vector<Write> w = save_writes(images[n], at);
    REQUIRE(w.size() > fc::kConfigBodySize);
    for (size_t cut = 0; cut <= w.size(); ++cut) {
      std::vector<uint8_t> torn = eeprom;
      apply(torn, w, cut);
      Config out;
      fc::ImageSlot loaded;
      const ConfigStatus s = load(torn, out, loaded);
      if (cut == w.size()) {
        CHECK(s == ConfigStatus::loaded);
        CHECK(same(out, images[n]));
        CHECK(loaded.slot == at.slot);
        CHECK(loaded.seq == at.seq);
      } else if (n == 0) {
        CHECK(s == ConfigStatus::defaults_erased);
        CHECK(same(out, defaults()));
      } else {
        CHECK(s == ConfigStatus::loaded);
        CHECK(same(out, images[n - 1]));
        CHECK(loaded.slot == before.slot);
      }
    }
    apply(eeprom, w, w.size());
    CHECK(at.seq == n + 1);
    CHECK(at.slot == n % 2);
  }
}

TEST_CASE("a save never writes the slot the running image came from") {
  std::vector<uint8_t> eeprom(fc::kConfigEepromSize, 0xFF);
  fc::ImageSlot at;
  for (int n = 0; n < 3; ++n) {
    const fc::ImageSlot running = at;
    for (const Write& w : save_writes(with_kp(10.0f + n), at)) {
      if (running.slot != fc::kNoSlot) {
        CHECK(w.at / proto::kEepromSlotBytes != running.slot);
      }
      eeprom[w.at] = w.b;
    }
  }
  // a rebooted board continues where the last save left off
  Config out;
  fc::ImageSlot loaded;
  REQUIRE(load(eeprom, out, loaded) == ConfigStatus::loaded);
  CHECK(loaded.slot == at.slot);
  CHECK(loaded.seq == 3);
  CHECK(same(out, with_kp(12.0f)));
}

TEST_CASE("a corrupt slot: the other one loads and the status says so") {
  std::vector<uint8_t> eeprom(fc::kConfigEepromSize, 0xFF);
  fc::ImageSlot at;
  save_into(eeprom, with_kp(21.0f), at);  // slot 0, seq 1
  save_into(eeprom, with_kp(22.0f), at);  // slot 1, seq 2
  for (uint8_t bad = 0; bad < 2; ++bad) {
    std::vector<uint8_t> torn = eeprom;
    torn[bad * proto::kEepromSlotBytes + fc::kConfigImageSize - 1] ^= 0x40;
    Config out;
    fc::ImageSlot loaded;
    CHECK(load(torn, out, loaded) == ConfigStatus::loaded_slot_corrupt);
    CHECK(loaded.slot == 1 - bad);
    CHECK(same(out, with_kp(bad ? 21.0f : 22.0f)));
    // both corrupt: the defaults
    torn[(1 - bad) * proto::kEepromSlotBytes + 9] ^= 0x01;
    CHECK(load(torn, out, loaded) == ConfigStatus::defaults_bad_checksum);
    CHECK(loaded.slot == fc::kNoSlot);
    CHECK(same(out, defaults()));
  }
}

TEST_CASE("the later sequence number loads, across the wrap") {
  std::vector<uint8_t> eeprom(fc::kConfigEepromSize, 0xFF);
  fc::config_serialize(with_kp(31.0f), eeprom.data(), 0xFFFF);
  fc::config_serialize(with_kp(32.0f), eeprom.data() + proto::kEepromSlotBytes, 0);
  Config out;
  fc::ImageSlot loaded;
  REQUIRE(load(eeprom, out, loaded) == ConfigStatus::loaded);
  CHECK(loaded.slot == 1);
  CHECK(same(out, with_kp(32.0f)));
  save_into(eeprom, with_kp(33.0f), loaded);
  CHECK(loaded.slot == 0);
  CHECK(loaded.seq == 1);
  REQUIRE(load(eeprom, out, loaded) == ConfigStatus::loaded);
  CHECK(same(out, with_kp(33.0f)));
}

TEST_CASE("an image of the previous layout is reported; a save replaces it") {
  std::vector<uint8_t> eeprom(fc::kConfigEepromSize, 0xFF);
  eeprom[0] = 2;  // layout 2: one image at address 0
  Config out;
  fc::ImageSlot at;
  CHECK(load(eeprom, out, at) == ConfigStatus::defaults_old_layout);
  CHECK(same(out, defaults()));
  save_into(eeprom, with_kp(41.0f), at);
  CHECK(load(eeprom, out, at) == ConfigStatus::loaded);
  CHECK(same(out, with_kp(41.0f)));
}
