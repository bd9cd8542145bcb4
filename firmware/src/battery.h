// The flight battery's voltage, read like MultiWii's VBAT: a resistor divider on an analog pin,
// sampled slowly (every LoopTimer lap, 64 ms). Never waits for the ADC: each sample reads the
// conversion the previous one started (13 ADC clocks, ~0.1 ms, long done) and starts the next.
#pragma once
#include <stdint.h>

namespace battery {

void begin();    // selects the pin and starts the first conversion
void sample();   // reads the finished conversion, starts the next
uint8_t vbat();  // 0.1 V (MSP ANALOG), 0 before the first sample

}  // namespace battery
