// ESC pulses on timers 3 and 4: 16-bit fast PWM mode 14 (ICR top), prescaler 8 = 0.5 us ticks,
// 400 Hz. Mode 14 is what real ESCs need and what simavr 1.6 emulates exactly (MultiWii's
// phase-correct mode 10 produces no pulses there). Motor n -> output per proto::kMotorTimer and
// kMotorChannel (Mega pins 3, 5, 6, 2 = OC3C, OC3A, OC4A, OC3B).
#pragma once
#include <stdint.h>

#include "types.h"

class EscOutput {
 public:
  void begin(uint16_t min_us);  // the first pulse on every output is already min_us
  // Every tick, mostly unchanged: one branch-free compare of all four, inline.
  __attribute__((always_inline)) void write(const fc::Motors& m) {
    if ((m.us[0] ^ us_[0]) | (m.us[1] ^ us_[1]) | (m.us[2] ^ us_[2]) | (m.us[3] ^ us_[3])) {
      update(m);
    }
  }

 private:
  void update(const fc::Motors& m);

  volatile uint16_t* ocr_[4] = {};
  uint16_t us_[4] = {};
};
