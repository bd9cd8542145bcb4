// The main loop's period, as MultiWii's MSP_STATUS reports it (its cycleTime): the time from one
// loop start to the next, here averaged over kLoops loops so that it costs one micros() per
// kLoops ticks instead of one per tick. Ticks the loop overran are in the average.
#pragma once
#include <Arduino.h>
#include <stdint.h>

class LoopTimer {
 public:
  // Once per loop; writes the period in us to `out` every kLoops loops.
  void lap(uint16_t& out) {
    if (++loops_ != kLoops) return;
    loops_ = 0;
    const uint32_t now = micros();
    const uint32_t us = (now - last_) / kLoops;
    if (started_) out = static_cast<uint16_t>(us > UINT16_MAX ? UINT16_MAX : us);
    started_ = true;
    last_ = now;
  }

 private:
  static constexpr uint8_t kLoops = 64;
  uint8_t loops_ = 0;
  bool started_ = false;
  uint32_t last_ = 0;
};
