// On the AVR itself: fastmath.h's inline-assembly products and shifts against the compiler's for
// the corner operands and a pseudo-random sequence (their host build is the plain product, so only
// the target can test them). Prints "OK <n>" or "BAD <n>" (n: the mismatches) on USART0 and
// stops; tests/firmware/test_avr_arithmetic.py builds it with avr-g++ and runs it under simavr.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "fastmath.h"

namespace {

uint32_t seed = 1;
uint16_t next_operand() {
  seed = seed * 1103515245u + 12345u;
  return static_cast<uint16_t>(seed >> 8);
}

// Out of line, so the compiler cannot fold the references into the products under test.
__attribute__((noinline)) int32_t reference(int16_t a, int16_t b) {
  return static_cast<int32_t>(a) * b;
}
__attribute__((noinline)) int32_t reference_u(uint16_t a, int16_t b) {
  return static_cast<int32_t>(a) * b;
}
__attribute__((noinline)) uint32_t reference_uu(uint16_t a, uint16_t b) {
  return static_cast<uint32_t>(a) * b;
}

uint32_t mismatches(int16_t a, int16_t b) {
  return (fc::mul16(a, b) != reference(a, b)) + (fc::mul16(a, a) != reference(a, a)) +
         (fc::mul16u(static_cast<uint16_t>(a), b) != reference_u(static_cast<uint16_t>(a), b)) +
         (fc::mul16uu(static_cast<uint16_t>(a), static_cast<uint16_t>(b)) !=
          reference_uu(static_cast<uint16_t>(a), static_cast<uint16_t>(b))) +
         (fc::q15_high(reference(a, b)) != static_cast<int16_t>(reference(a, b) >> 15)) +
         (fc::shr15(reference(a, b) * 3) != (reference(a, b) * 3) >> 15) +
         (fc::shr_words<13>(reference(a, b) ^ 0x5A5A5) != (reference(a, b) ^ 0x5A5A5) >> 13) +
         (fc::shr_words<9>(reference(a, b) ^ -77) != (reference(a, b) ^ -77) >> 9);
}

void put(char c) {
  while (!(UCSR0A & _BV(UDRE0))) {
  }
  UDR0 = c;
}

}  // namespace

int main() {
  UCSR0B = _BV(TXEN0);
  static const int16_t kCorner[] = {0,   1,   -1,    127,    128,    -128,   -129,
                                    255, 256, 32767, -32767, -32768, 0x7f80, -0x7f80};
  uint32_t bad = 0;
  for (int16_t a : kCorner) {
    for (int16_t b : kCorner) bad += mismatches(a, b);
  }
  for (uint32_t k = 0; k < 100000; ++k) {
    const int16_t a = static_cast<int16_t>(next_operand());
    bad += mismatches(a, static_cast<int16_t>(next_operand()));
  }
  for (const char* p = bad ? "BAD " : "OK "; *p; ++p) put(*p);
  char digits[11];
  uint8_t n = 0;
  do {
    digits[n++] = static_cast<char>('0' + bad % 10);
    bad /= 10;
  } while (bad);
  while (n) put(digits[--n]);
  put('\n');
  cli();
  sleep_cpu();
}
