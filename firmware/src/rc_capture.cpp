#include "rc_capture.h"

#include <avr/interrupt.h>
#include <avr/io.h>

static_assert((rc_capture::kQueue & (rc_capture::kQueue - 1)) == 0, "queue size: a power of two");

namespace rc_capture {

volatile uint8_t head = 0;
uint8_t tail = 0;
volatile uint16_t queue[kQueue];

void begin() {
  DDRL &= static_cast<uint8_t>(~_BV(PL1));  // ICP5 input, pulled up
  PORTL |= _BV(PL1);
  TCCR5A = 0;                       // normal mode: counts 0..0xFFFF, wraps
  TCCR5B = _BV(ICNC5) | _BV(CS51);  // noise canceler, falling edge (ICES5 = 0), clk/8
  TIFR5 = _BV(ICF5);
  TIMSK5 = _BV(ICIE5);
}

}  // namespace rc_capture

// Small on purpose: ICR5 into the queue, nothing else.
ISR(TIMER5_CAPT_vect) {
  const uint8_t h = rc_capture::head;
  rc_capture::queue[h & (rc_capture::kQueue - 1)] = ICR5;
  rc_capture::head = static_cast<uint8_t>(h + 1);
}
