// The 1 kHz scheduler tick (Timer2, CTC) and its heartbeat counter.
#pragma once
#include <avr/interrupt.h>
#include <avr/io.h>
#include <stdint.h>

// +1 per tick. The emulator's supervisor finds this symbol in the ELF and declares a hang when
// it stops advancing: keep the name, the C linkage and the external visibility.
extern "C" volatile uint32_t qh_tick_count;

// Starts the tick; also stops timers 1 and 5, which Arduino's init() runs in phase-correct PWM
// for analogWrite: simavr 1.6 emulates that mode at great cost. Timer 1 stays unused; timer 5
// restarts in normal mode as the RC input capture (rc_capture.h).
void scheduler_begin();

// The firmware's clock is the tick: one per millisecond exactly (Arduino's millis() steps by
// 1.024 ms and needs Timer0's overflow interrupt, which main.cpp turns off once the sensors'
// set-up, the last user of delay(), is done).
constexpr uint8_t kTickTop = 249;  // Timer2 counts 0..249 at 4 us per count

// Microseconds, 4 us resolution, modulo 2^16: a stopwatch for spans far below 65 ms (a control
// cycle). A tick whose compare flag is pending but not yet counted is added here.
inline uint16_t clock_us16() {
  const uint8_t sreg = SREG;
  cli();
  uint16_t tick = static_cast<uint16_t>(qh_tick_count);
  const uint8_t count = TCNT2;
  if ((TIFR2 & _BV(OCF2A)) && count < kTickTop / 2) ++tick;
  SREG = sreg;
  return static_cast<uint16_t>(tick * 1000u + count * 4u);
}
