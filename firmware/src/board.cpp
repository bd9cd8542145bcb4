#include "board.h"

#include <EEPROM.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <string.h>

#include "battery.h"

namespace {

constexpr uint8_t kPaint = 0xC5;
// The lock byte sits at the EEPROM's last cell, its key in the four below, outside the config
// slots: an erased cell (0xFF) or any value but kLocked reads as unlocked.
constexpr int kLockAddress = E2END;
constexpr int kKeyAddress = E2END - 4;
constexpr uint8_t kLocked = 0x4C;
static_assert(fc::kConfigEepromSize <= kKeyAddress, "both config slots fit below the lock");

fc::ImageSlot image_slot;  // the slot the running config came from, which a save leaves alone

// Survive the .bss clearing that runs after early_init().
uint8_t mcusr_at_boot __attribute__((section(".noinit")));
const uint8_t* painted_top __attribute__((section(".noinit")));  // SP when the paint ran

constexpr uint8_t kScanPerTick = 4;

}  // namespace

extern uint8_t _end;  // end of .bss: nothing uses the heap, so the stack grows down towards it

// Runs in .init3: after the stack pointer is set, before .data/.bss and constructors. naked, so
// it pushes nothing and falls through to the next init section. A watchdog reset leaves the
// watchdog running at its shortest period: it must be stopped before the slow boot.
extern "C" void early_init() __attribute__((naked, used, section(".init3")));
extern "C" void early_init() {
  mcusr_at_boot = MCUSR;
  MCUSR = 0;
  wdt_disable();
  painted_top = reinterpret_cast<uint8_t*>(SP);
  for (uint8_t* p = &_end; p < painted_top; ++p) *p = kPaint;
}

AvrBoard::AvrBoard(const Mpu6050& imu, const Ms5611& baro)
    : imu_(imu), baro_(baro), deepest_(painted_top), cursor_(&_end) {}

// Scanning the whole painted region at once takes ~2 ms, longer than the HIL latency budget:
// a few bytes per tick keep the high-water mark current (a sweep of 6 KB every ~1.5 s) and
// never stall a control cycle. The common case, a group of bytes all still painted, is one
// test of the group; only a group holding the mark is searched byte by byte.
void AvrBoard::watch_stack() {
  const uint8_t* cursor = cursor_;
  const uint8_t* deepest = deepest_;
  if (deepest - cursor < kScanPerTick) {  // the last, partial group, then a new sweep
    for (; cursor < deepest; ++cursor) {
      if (*cursor != kPaint) deepest = cursor;
    }
    cursor_ = &_end;
    deepest_ = deepest;
    return;
  }
  static_assert(kScanPerTick == 4, "the group test reads four bytes");
  if ((cursor[0] ^ kPaint) | (cursor[1] ^ kPaint) | (cursor[2] ^ kPaint) | (cursor[3] ^ kPaint)) {
    while (*cursor == kPaint) ++cursor;
    deepest_ = cursor;
    cursor_ = &_end;
    return;
  }
  cursor_ = cursor + kScanPerTick;
}

uint16_t AvrBoard::stack_free() { return static_cast<uint16_t>(deepest_ - &_end); }

uint8_t AvrBoard::reset_cause() { return mcusr_at_boot; }

uint8_t AvrBoard::vbat() { return battery::vbat(); }

void AvrBoard::raw_imu(proto::RawImuOut& out) {
  int16_t acc[3], gyro[3];
  imu_.multiwii(acc, gyro);
  memcpy(out.acc, acc, sizeof acc);
  memcpy(out.gyro, gyro, sizeof gyro);
  memset(out.mag, 0, sizeof out.mag);  // no magnetometer
}

void AvrBoard::baro(proto::QhBaroOut& out) {
  memset(&out, 0, sizeof out);
  if (!baro_.present()) return;
  out.present = 1;
  out.pressure = baro_.pressure_x16();
  out.temperature = static_cast<int16_t>(baro_.temp_cdeg());
  out.samples = baro_.samples();
  out.errors = baro_.errors();
}

// Byte by byte, without an image buffer on the stack (the image is ~300 bytes).
void AvrBoard::save_config(const fc::Config& c) {
  fc::config_save(
      c,
      [](uint16_t i, uint8_t b) {
        EEPROM.update(i, b);  // ~3.4 ms per changed byte on hardware
        wdt_reset();
      },
      image_slot);
}

// The key first: a lock byte written after it never stands for a half-written key.
void AvrBoard::save_lock(bool locked, uint32_t key) {
  for (uint8_t i = 0; i < 4; ++i)
    EEPROM.update(kKeyAddress + i, static_cast<uint8_t>(key >> 8 * i));
  EEPROM.update(kLockAddress, locked ? kLocked : 0xFF);
}

bool AvrBoard::load_lock(uint32_t& key) {
  key = 0;
  for (uint8_t i = 0; i < 4; ++i)
    key |= static_cast<uint32_t>(EEPROM.read(kKeyAddress + i)) << 8 * i;
  return EEPROM.read(kLockAddress) == kLocked;
}

proto::ConfigStatus AvrBoard::load_config(fc::Config& c) {
  return fc::config_load(
      c, [](uint16_t i) { return EEPROM.read(i); }, image_slot);
}
