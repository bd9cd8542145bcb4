// The flight battery's voltage, read like MultiWii's VBAT: a resistor divider on an analog pin,
// sampled slowly. Never waits for the ADC: each sample reads the conversion the previous one
// started (13 ADC clocks, ~0.1 ms, long done) and starts the next.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace battery {

extern uint16_t last_sample_ms;  // the tick's low 16 bits at the last sample

void begin();                    // selects the pin and starts the first conversion
void sample(uint16_t now_ms);    // reads the finished conversion, starts the next
uint8_t vbat();                  // 0.1 V (MSP ANALOG), 0 before the first sample

// Every tick: inline and 16-bit, so the ticks between samples cost a few cycles.
inline void poll(uint32_t tick) {
  const uint16_t now = static_cast<uint16_t>(tick);
  if (static_cast<uint16_t>(now - last_sample_ms) >= proto::kVbatEveryMs) sample(now);
}

}  // namespace battery
