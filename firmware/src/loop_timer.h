// The main loop's period, as MultiWii's MSP_STATUS reports it (its cycleTime): the time from one
// loop start to the next, averaged over kLoops loops. Each loop starts on a scheduler tick, so
// the ticks between laps are the time (1 ms each; ticks an overrunning loop missed are
// in the average) and no clock needs reading. Other slow work (the battery) rides on the same
// count rather than keep a clock of its own.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

class LoopTimer {
 public:
  // Once per loop, with the tick it started on; every kLoops loops writes the period in us to
  // `out` and returns true.
  bool lap(uint32_t tick, uint16_t& out) {
    if (++loops_ != kLoops) return false;
    loops_ = 0;
    const uint32_t us = (tick - last_) * (1000000u / proto::kTickHz) / kLoops;
    if (started_) out = static_cast<uint16_t>(us > UINT16_MAX ? UINT16_MAX : us);
    started_ = true;
    last_ = tick;
    return true;
  }

 private:
  static constexpr uint8_t kLoops = 64;  // 64 ms at the 1 kHz tick (a power of two: a shift)
  uint8_t loops_ = 0;
  bool started_ = false;
  uint32_t last_ = 0;
};
