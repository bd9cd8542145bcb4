// PPM receiver input (protocol.toml [rc]) on ICP5, Mega pin 48 = PL1, with the pull-up on (an
// unplugged receiver leaves the line idle high). Timer5 runs free at clk/8 (0.5 us ticks) and
// captures every falling edge, noise canceler on; the capture interrupt only queues ICR5, and
// drain() hands the queue to fc::PpmDecoder (through the stabilizer) once per tick. Input capture
// times an edge to the tick whatever the CPU is doing (measured under the emulator: +-0.5 us with
// the I2C bus busy, where pin-change or INTn interrupts reading the timer are off by up to 10 us).
#pragma once
#include <stdint.h>

namespace rc_capture {

constexpr uint8_t kQueue = 16;  // ~14 ms of channels: more than the longest tick stall in flight

void begin();  // after scheduler_begin(), which stops the timer Arduino starts

extern volatile uint8_t head;  // written by the capture interrupt
extern uint8_t tail;
extern volatile uint16_t queue[kQueue];

inline bool pending() { return head != tail; }

// Calls edge(ticks) for each queued capture, oldest first; returns false if captures were lost
// (the queue overflowed while the loop stalled: the queue is emptied and the decoder must wait
// for the next sync gap).
template <class F>
bool drain(F edge) {
  const uint8_t h = head;  // one byte: read atomically
  // Near full the interrupt may be rewriting the entry being read: treat that as lost too.
  if (static_cast<uint8_t>(h - tail) > kQueue - 2) {
    tail = h;
    return false;
  }
  while (tail != h) {
    edge(queue[tail & (kQueue - 1)]);
    ++tail;
  }
  return true;
}

}  // namespace rc_capture
