// The main loop's period, as MultiWii's MSP_STATUS reports it (its cycleTime): the time from one
// loop start to the next, here averaged over kLoops loops so that it costs one micros() per
// kLoops ticks instead of one per tick. Ticks the loop overran are in the average. Other slow
// work (the battery) rides on the same count rather than keep a clock of its own.
#pragma once
#include <Arduino.h>
#include <stdint.h>

class LoopTimer {
 public:
  // Once per loop; every kLoops loops writes the period in us to `out` and returns true.
  bool lap(uint16_t& out) {
    if (++loops_ != kLoops) return false;
    loops_ = 0;
    const uint32_t now = micros();
    const uint32_t us = (now - last_) / kLoops;
    if (started_) out = static_cast<uint16_t>(us > UINT16_MAX ? UINT16_MAX : us);
    started_ = true;
    last_ = now;
    return true;
  }

 private:
  static constexpr uint8_t kLoops = 64;  // 64 ms at the 1 kHz tick
  uint8_t loops_ = 0;
  bool started_ = false;
  uint32_t last_ = 0;
};
