#include "scheduler.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "protocol_gen.h"

extern "C" {
volatile uint32_t qh_tick_count __attribute__((used)) = 0;
}

// Every millisecond, so by hand: +1 on the low byte, carried into the next only when a byte
// wraps, with one scratch register. The compiler's version saves six registers (~55 cycles per
// tick; this ~20).
ISR(TIMER2_COMPA_vect, ISR_NAKED) {
  asm volatile(
      "push r24\n\t"
      "in r24, __SREG__\n\t"
      "push r24\n\t"
      "lds r24, qh_tick_count\n\t"
      "inc r24\n\t"
      "sts qh_tick_count, r24\n\t"
      "brne 1f\n\t"
      "lds r24, qh_tick_count+1\n\t"
      "inc r24\n\t"
      "sts qh_tick_count+1, r24\n\t"
      "brne 1f\n\t"
      "lds r24, qh_tick_count+2\n\t"
      "inc r24\n\t"
      "sts qh_tick_count+2, r24\n\t"
      "brne 1f\n\t"
      "lds r24, qh_tick_count+3\n\t"
      "inc r24\n\t"
      "sts qh_tick_count+3, r24\n"
      "1:\tpop r24\n\t"
      "out __SREG__, r24\n\t"
      "pop r24\n\t"
      "reti\n\t" ::
          : "memory");
}

void scheduler_begin() {
  TCCR1A = TCCR1B = 0;
  TCCR5A = TCCR5B = 0;
  constexpr uint32_t kPrescaler = 64;
  constexpr uint32_t kTop = F_CPU / kPrescaler / proto::kTickHz - 1;
  static_assert(kTop == kTickTop && F_CPU % (kPrescaler * proto::kTickHz) == 0,
                "the tick is 1 ms of 4 us counts: tick_hz 1000 at 16 MHz");
  TCCR2B = 0;
  TCNT2 = 0;
  OCR2A = kTop;
  TCCR2A = _BV(WGM21);  // CTC, top OCR2A
  TIFR2 = _BV(OCF2A);
  TIMSK2 = _BV(OCIE2A);
  TCCR2B = _BV(CS22);  // clk/64 (Timer2's own prescaler table)
}
