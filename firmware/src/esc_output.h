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
  __attribute__((noinline)) void write(
      const fc::Motors& m);  // an unchanged output's OCR is not rewritten

 private:
  volatile uint16_t* ocr_[4] = {};
  uint16_t us_[4] = {};
};
