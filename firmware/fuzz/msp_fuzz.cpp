// libFuzzer target: arbitrary bytes through the MSP parsers and handler of a live stabilizer,
// with the failsafe and the control law running as time advances; bytes 768..1023 of every
// 1 KB are PPM edge intervals for the RC decoder instead (byte * 16 ticks of 0.5 us). Traps when
// a reply is not a well-formed frame inside its buffer, a motor leaves its range, disarmed
// motors are not at motor_min, or a request leaves the config (gains, system, trajectory table)
// invalid. Build and run: tests/firmware/test_fuzz.py.
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "config.h"
#include "msp_handler.h"
#include "stabilizer.h"

namespace {

struct FuzzBoard : fc::Board {
  void raw_imu(proto::RawImuOut& out) override { memset(&out, 0, sizeof out); }
  uint16_t i2c_errors() override { return 0; }
  uint16_t stack_free() override { return 1000; }
  uint8_t reset_cause() override { return 1; }
  uint32_t build_hash() override { return 0; }
  uint8_t vbat() override { return 0; }
  void save_config(const fc::Config& c) override {
    uint8_t image[fc::kConfigImageSize];
    fc::config_serialize(c, image);
    fc::Config back;
    check(fc::config_deserialize(image, back) == proto::ConfigStatus::loaded);
  }
  void save_lock(bool, uint32_t) override {}
  static void check(bool ok) {
    if (!ok) __builtin_trap();
  }
};

void check_reply(const uint8_t* out, uint8_t n) {
  if (n == 0) return;
  FuzzBoard::check(n >= fc::kMspOverhead && n <= fc::kMspFrameMax);
  FuzzBoard::check(out[0] == '$' && out[1] == 'M' && (out[2] == '>' || out[2] == '!'));
  FuzzBoard::check(out[3] + fc::kMspOverhead == n);
  uint8_t crc = 0;
  for (uint8_t i = 3; i < n - 1; ++i) crc ^= out[i];
  FuzzBoard::check(crc == out[n - 1]);
}

void check_state(const fc::Stabilizer& st) {
  const proto::QhConfigOut& c = st.config().sys;
  FuzzBoard::check(fc::config_valid(st.config()));
  FuzzBoard::check(fc::sys_valid(c));
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) {
    FuzzBoard::check(fc::gains_valid(i, st.config().gains[i]));
  }
  for (uint16_t m : st.motors().us) {
    if (st.armed()) {
      FuzzBoard::check(m == c.motor_min_us || (m >= c.motor_idle_us && m <= c.motor_max_us));
    } else {
      FuzzBoard::check(m == c.motor_min_us);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fc::Config config;
  fc::config_defaults(config);
  fc::Stabilizer st;
  st.begin(config, proto::ConfigStatus::loaded, true);
  FuzzBoard board;
  fc::MspHandler msp(st, board);
  fc::MspParser ports[2];
  uint32_t now = 0;
  uint16_t ppm_ticks = 0;
  constexpr size_t kCanary = 16;
  for (size_t i = 0; i < size; ++i) {
    if ((i & 0x3FF) >= 768) {
      ppm_ticks = static_cast<uint16_t>(ppm_ticks + data[i] * 16);
      st.rc_edge(ppm_ticks, now);
      if (data[i] == 0) st.rc_idle(now + 100);
      check_state(st);
      continue;
    }
    uint8_t out[fc::kMspFrameMax + kCanary];
    memset(out, 0xA5, sizeof out);
    // Two ports, switching every 256 bytes, each with its own parser.
    fc::MspParser& port = ports[(i >> 8) & 1];
    check_reply(out, msp.feed(port, data[i], now, out));
    while (port.replaying()) check_reply(out, msp.dispatch(port, port.resume(), now, out));
    for (size_t k = fc::kMspFrameMax; k < sizeof out; ++k) FuzzBoard::check(out[k] == 0xA5);
    if ((i & 7) == 7) {  // a millisecond per 8 bytes: about the link's byte rate
      st.tick(++now);
      if (st.due()) st.run();
    }
    check_state(st);
  }
  return 0;
}
