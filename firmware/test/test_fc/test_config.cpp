// EEPROM image: round trip, checksum, old layout, range checks.
#include <doctest.h>
#include <math.h>
#include <string.h>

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
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.motor_min_us = 1100; }));   // above idle
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.hover_us = 1050; }));       // below idle
  CHECK_FALSE(with([](proto::QhConfigOut& s) { s.hover_us = 2100; }));       // above max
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
