// The 1 kHz scheduler tick (Timer2, CTC) and its heartbeat counter.
#pragma once
#include <stdint.h>

// +1 per tick. The emulator's supervisor finds this symbol in the ELF and declares a hang when
// it stops advancing: keep the name, the C linkage and the external visibility.
extern "C" volatile uint32_t qh_tick_count;

// Starts the tick; also stops timers 1 and 5, which Arduino's init() runs in phase-correct PWM
// for analogWrite: simavr 1.6 emulates that mode at great cost. Timer 1 stays unused; timer 5
// restarts in normal mode as the RC input capture (rc_capture.h).
void scheduler_begin();
