// Link-loss detection for the HIL stream: once a state has arrived, a silence longer than
// failsafe_ms expires the stream (the stabilizer then cuts the motors and disarms).
#pragma once
#include <stdint.h>

namespace fc {

class Failsafe {
 public:
  void feed(uint32_t now_ms) {
    last_ms_ = now_ms;
    active_ = true;
  }
  // A state arrived no longer than timeout_ms ago.
  bool fresh(uint32_t now_ms, uint16_t timeout_ms) const {
    return active_ && now_ms - last_ms_ <= timeout_ms;
  }
  // True exactly once, at the tick that finds an active stream silent too long. Checked every
  // tick for each input: the inactive case stays inline, a couple of cycles.
  __attribute__((always_inline)) bool expired(uint32_t now_ms, uint16_t timeout_ms) {
    return active_ && expire(now_ms, timeout_ms);
  }
  uint32_t age_ms(uint32_t now_ms) const { return now_ms - last_ms_; }

 private:
  bool expire(uint32_t now_ms, uint16_t timeout_ms) {
    if (fresh(now_ms, timeout_ms)) return false;
    active_ = false;
    return true;
  }

  uint32_t last_ms_ = 0;
  bool active_ = false;
};

}  // namespace fc
