// quadhil flight controller, ATmega2560. The CPU sleeps (SLEEP_MODE_IDLE) between scheduler
// ticks; interrupts (UART bytes, PPM edge captures, the tick itself) only fill buffers.
// Each tick drains the received bytes through the ports' MSP parsers and the PPM captures
// through the RC decoder, checks the failsafes, samples the IMU and polls the barometer when
// the state is onboard, and runs the control law if a new state has arrived: a HIL frame
// reaches the OCRs within one tick plus the compute time. Working once per tick instead of once per
// byte keeps a wake-up to a few instructions, which is what lets the emulator fast-forward.
#include <Arduino.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "altitude_estimator.h"
#include "attitude_estimator.h"
#include "baro.h"
#include "battery.h"
#include "board.h"
#include "esc_output.h"
#include "imu.h"
#include "loop_timer.h"
#include "msp_handler.h"
#include "rc_capture.h"
#include "scheduler.h"
#include "stabilizer.h"
#include "uart.h"

namespace {

constexpr uint8_t kImuEveryTicks = proto::kTickHz / proto::kOnboardRateHz;
static_assert(proto::kTickHz % proto::kOnboardRateHz == 0, "onboard rate divides the tick");

Mpu6050 imu;
Ms5611 baro;
AvrBoard board(imu, baro);
fc::Stabilizer stabilizer;
fc::MspHandler msp(stabilizer, board);
fc::AttitudeEstimator estimator;
fc::AltitudeEstimator altitude;
bool altitude_armed = false;  // the arming state the altitude's origin was last set for
EscOutput esc;
fc::MspParser usb_parser, radio_parser;
uint8_t radio_uart = 0;  // the USART radio is open on, 0: none
uint32_t last_tick = 0, last_imu_tick = 0;
LoopTimer loop_timer;
uint8_t esc_version = 0;  // the stabilizer's motors_version() last written to the ESCs

void open_radio(uint8_t n) {
  radio.end();
  radio_parser.reset();
  radio_uart = n;
  if (n) radio.begin(n, proto::kBaud);
}

// Out of line and rare: the reply buffer and the inlined MSP handler make a large stack frame,
// which the per-byte path should not set up.
__attribute__((noinline)) void respond(Uart& port, const fc::MspParser& parser,
                                       fc::MspParser::Result r, uint32_t now) {
  uint8_t out[fc::kMspFrameMax];
  const uint8_t n = msp.dispatch(parser, r, now, out);
  if (!n) return;
  // drain_bytes() made room before the frame's last byte; counted should that ever fail.
  if (port.tx_free() >= n) {
    port.write(out, n);
  } else {
    ++stabilizer.counters.tx_dropped;
  }
}

// Flow control as MultiWii 2.4's: a request's last byte stays in the receive ring until the
// transmit ring has room for its reply (the HIL frame has none, so it never waits).
__attribute__((always_inline)) inline bool room_for_reply(const Uart& port,
                                                          const fc::MspParser& parser) {
  return !parser.at_crc() || !proto::replies(parser.cmd()) ||
         port.tx_free() >= proto::kMspReplyMax + fc::kMspOverhead;
}

// The bytes of a failed frame parsed again (MspParser::resume); false: waiting for room.
__attribute__((noinline)) bool replay(Uart& port, fc::MspParser& parser, uint32_t now) {
  while (parser.replaying()) {
    if (!room_for_reply(port, parser)) return false;
    const fc::MspParser::Result r = parser.resume();
    if (r != fc::MspParser::kNone) respond(port, parser, r, now);
  }
  return true;
}

// Inline: main() never returns, so its registers are saved once; out of line, the ~4 calls per
// HIL period each saved and restored 18 of them (~80 cycles a call).
__attribute__((always_inline)) inline void drain_bytes(Uart& port, fc::MspParser& parser,
                                                       uint32_t now) {
  parser.mark(now);
  if (parser.replaying() && !replay(port, parser, now)) return;
  while (port.available()) {
    if (parser.in_payload()) {  // most bytes: straight from the ring into the frame
      const uint8_t* run;
      const uint8_t n = port.peek(run);
      port.skip(parser.feed_payload(run, n));
      continue;
    }
    if (!room_for_reply(port, parser)) return;
    const fc::MspParser::Result r = parser.feed(port.read());
    if (r == fc::MspParser::kNone) continue;
    respond(port, parser, r, now);
    if (r == fc::MspParser::kBadCrc && !replay(port, parser, now)) return;
  }
}

__attribute__((noinline)) void expire(fc::MspParser& parser, uint32_t now) {
  if (parser.expired(now)) ++stabilizer.counters.rx_timeout;
}

// Every tick, twice: the common case (nothing received, no frame pending) is a few compares.
__attribute__((always_inline)) inline void drain(Uart& port, fc::MspParser& parser, uint32_t now) {
  if (port.available() || parser.replaying()) {
    drain_bytes(port, parser, now);
  } else if (parser.busy()) {
    expire(parser, now);
  }
}

// The sample whose read the last tick started, through the estimator. Out of line: inlined,
// the estimator's large frame is set up by every tick, sampled or not.
__attribute__((noinline)) void sample_imu(uint32_t now) {
  if (!imu.finish_read()) return;
  if (stabilizer.acc_calibrating() && stabilizer.acc_calibration_sample(imu.raw_acc())) {
    board.save_config(stabilizer.config());  // the zero is kept at once, as 2.4 keeps it
  }
  int16_t gyro[3], acc[3];
  imu.body_counts(gyro, acc);
  estimator.update(gyro, acc);
  altitude.imu(acc, estimator.gravity());
  if (stabilizer.armed() != altitude_armed) {
    altitude_armed = stabilizer.armed();
    if (altitude_armed) altitude.zero();  // the flight's origin: where it was armed
  }
  fc::State est;
  estimator.write(est);
  stabilizer.onboard_state(est, now);
  stabilizer.onboard_altitude(altitude.z(), altitude.vz());
}

// Out of line: called only once a conversion's time is up (Ms5611::converting inline).
__attribute__((noinline)) void poll_baro(uint32_t now) {
  if (baro.poll(now)) altitude.baro(baro.pressure_x16(), baro.elapsed_ms());
}

// The PPM captures since the last tick, through the decoder (a frame every ~22 ms).
void poll_rc(uint32_t now) {
  if (!rc_capture::pending()) {
    stabilizer.rc_idle(now);
    return;
  }
  if (!rc_capture::drain([now](uint16_t t) { stabilizer.rc_edge(t, now); })) {
    stabilizer.rc_lost_edges();
  }
}

// Every tick: the common case, motors unchanged since the last write, is one inline compare.
__attribute__((always_inline)) inline void output_motors() {
  if (stabilizer.motors_version() == esc_version) return;
  esc_version = stabilizer.motors_version();
  esc.write(stabilizer.motors());
}

// tick: the tick count, which is the firmware's time in milliseconds.
void on_tick(uint32_t tick) {
  const uint32_t now = tick;
  drain(usb, usb_parser, now);
  drain(radio, radio_parser, now);
  if (stabilizer.config().sys.telemetry_uart != radio_uart) {
    open_radio(stabilizer.config().sys.telemetry_uart);
  }
  poll_rc(now);
  stabilizer.tick(now);
  // While HIL states stream, the IMU and barometer are not used and their I2C time stays out
  // of the HIL period; without them, a board on the desk shows its readings (RAW_IMU, QH_BARO)
  // like a real one. The bus carries one transfer at a time: the read started on the last
  // tick is collected first (whatever the source is now), then the barometer has the idle bus
  // for its poll, then the next read starts.
  if (imu.reading()) sample_imu(now);
  const bool imu_sampled = imu.present() && (stabilizer.source() != proto::Source::hil ||
                                             !stabilizer.hil_streaming(now));
  if (imu_sampled && baro.present() && !baro.converting(now)) poll_baro(now);
  if (imu_sampled && tick - last_imu_tick >= kImuEveryTicks) {
    last_imu_tick = tick;
    imu.start_read();
  }
  if (stabilizer.due()) {
    const uint16_t start = clock_us16();
    stabilizer.run();
    output_motors();
    stabilizer.record_cycle(static_cast<uint16_t>(clock_us16() - start));
  } else {
    output_motors();  // a disarm (MSP or failsafe) between runs
    board.watch_stack();
  }
}

// Sleeps until the next tick and returns its count. The check runs with interrupts off, and
// sei's one-instruction delay means a tick arriving after it still wakes the sleep. Every
// interrupt (each serial byte) passes through this loop, so it compares the counter's low byte
// only: the watchdog (250 ms) resets the board long before 256 ticks could go unseen. The sleep
// enable bit stays set (setup()): this is the firmware's only sleep instruction.
uint32_t wait_for_tick() {
  const uint8_t seen = static_cast<uint8_t>(last_tick);
  for (;;) {
    cli();
    if (*reinterpret_cast<volatile uint8_t*>(&qh_tick_count) != seen) {
      const uint32_t tick = qh_tick_count;
      sei();
      return tick;
    }
    sei();
    sleep_cpu();
  }
}

}  // namespace

void setup() {
  fc::Config config;
  const proto::ConfigStatus status = AvrBoard::load_config(config);
  esc.begin(config.sys.motor_min_us);  // first, so the ESCs never see anything but min
  imu.begin();
  // The barometer is fused with the IMU's attitude and accelerometer and serves only the
  // onboard sources, which need the IMU: without one it is not probed. (After the IMU's
  // begin(), which starts the bus.)
  if (imu.present()) baro.begin();
  stabilizer.begin(config, status, imu.present());
  imu.use_acc_zero(stabilizer.config().mw.acc_zero);
  stabilizer.set_baro_present(baro.present());
  uint32_t lock_key;
  const bool locked = AvrBoard::load_lock(lock_key);
  msp.set_lock(locked, lock_key);
  open_radio(config.sys.telemetry_uart);
  scheduler_begin();
  rc_capture::begin();
  battery::begin();
  // Arduino's Timer0 overflow interrupt keeps millis() and micros(); past the sensors' set-up
  // (delay()) nothing reads them: the firmware's clock is the tick. Off, ~760 cycles per 8 ms.
  TIMSK0 &= static_cast<uint8_t>(~_BV(TOIE0));
  // Last, with nothing slow between it and the first tick's drain: bytes a host streams while
  // the board boots (as the closed loop does) collect in the receive ring until then, and a
  // burst during the IMU probe could overflow it and leave the parser a partial frame.
  usb.begin(0, proto::kBaud);
  set_sleep_mode(SLEEP_MODE_IDLE);
  sleep_enable();
  wdt_enable(WDTO_250MS);
}

void loop() {
  last_tick = wait_for_tick();
  wdt_reset();
  if (loop_timer.lap(last_tick, stabilizer.counters.loop_us)) battery::sample();
  on_tick(last_tick);
}
