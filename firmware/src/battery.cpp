#include "battery.h"

#include <avr/io.h>

#include "protocol_gen.h"

namespace battery {
namespace {

constexpr uint32_t kRTop = proto::kVbatRTopOhm, kRBottom = proto::kVbatRBottomOhm;
// 0.1 V per ADC count, a 5 V reference scaled up by the divider: 50 (kRTop + kRBottom) /
// (1023 kRBottom), as a 16.16 fixed-point factor (a multiply, not a 32-bit division)
constexpr uint32_t kScale =
    ((50ULL * (kRTop + kRBottom) << 16) + 1023ULL * kRBottom / 2) / (1023ULL * kRBottom);
static_assert(1023ULL * kScale + 0x8000 <= 0xFFFFFFFFULL, "the scaling fits 32 bits");
static_assert(proto::kVbatAdc < 16, "the ATmega2560 has ADC0-15");

uint8_t value = 0;

void start() { ADCSRA |= _BV(ADSC); }

}  // namespace

void begin() {
  // AVCC reference, the channel's mux bits (MUX5 in ADCSRB for ADC8-15); Arduino's init()
  // already enabled the ADC with its /128 clock
  ADMUX = _BV(REFS0) | (proto::kVbatAdc & 7);
  if (proto::kVbatAdc & 8) {
    ADCSRB |= _BV(MUX5);
  } else {
    ADCSRB &= ~_BV(MUX5);
  }
  start();
}

void sample() {
  if (ADCSRA & _BV(ADSC)) return;  // not converted yet: the next lap reads it
  const uint32_t v = (ADC * kScale + 0x8000) >> 16;
  value = static_cast<uint8_t>(v > 255 ? 255 : v);
  start();
}

uint8_t vbat() { return value; }

}  // namespace battery
