// PPM sum-signal decoding (protocol.toml [rc]) from input-capture timestamps. The AVR side
// (firmware/src/rc_capture) only queues Timer5's ICR5 at every falling edge (0.5 us ticks); this
// turns the intervals between falling edges into frames:
//   - an interval of sync_min_us or more is a sync gap: it ends the frame being collected and
//     starts the next one. Nothing is collected before the first sync gap.
//   - any other interval is the next channel's value; it must lie in [min_us, max_us], and a
//     frame may hold at most kRcChannelCount channels. A violation drops the frame and waits
//     for the next sync gap.
//   - a frame is valid with kRcChannelCount channels, or with min_channels..kRcChannelCount-1
//     channels when the previous frame had as many (a receiver sending fewer channels). A frame
//     whose count differs from the last one is what a lost or a spurious edge makes.
// The 16-bit timer wraps after 32.8 ms, so after a silence that long an interval means nothing:
// idle() notices the silence (kGapMs). A silence is longer than any sync gap, so the first edge
// after it (and the first one after boot) starts a frame. After lost captures (lost()) the
// decoder waits for a sync gap instead. Either way a partial first frame has too few channels
// to pass the count rule.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"

namespace fc {

class PpmDecoder {
 public:
  enum Result : uint8_t { kNone, kFrame, kBad };
  static constexpr uint8_t kTicksPerUs = 2;  // Timer5 at clk/8
  static constexpr uint8_t kGapMs = 30;      // < the 32.8 ms timer wrap, > any frame's gap

  // One falling edge: its capture timestamp and the time it was read. kFrame: channels() and
  // count() hold a new valid frame. kBad: a frame was dropped.
  Result edge(uint16_t ticks, uint32_t now_ms);
  // A tick without edges: after kGapMs of silence the timing restarts.
  void idle(uint32_t now_ms) {  // every tick: 16-bit time is enough for a 30 ms silence
    if (have_last_ && static_cast<uint16_t>(static_cast<uint16_t>(now_ms) - last_ms_) > kGapMs) {
      gap();
    }
  }
  // The line went silent: the next edge starts a frame.
  void gap();
  // Captures were lost (queue overflow): wait for the next sync gap.
  void lost() {
    gap();
    start_on_edge_ = false;
  }

  const uint16_t* channels() const { return frame_; }  // us; valid after kFrame
  uint8_t count() const { return frame_count_; }

 private:
  uint16_t collecting_[proto::kRcChannelCount] = {};
  uint16_t frame_[proto::kRcChannelCount] = {};
  uint16_t last_ms_ = 0;  // low half of the time of the last edge
  uint16_t last_ticks_ = 0;
  uint8_t n_ = 0, frame_count_ = 0, last_count_ = 0;
  bool have_last_ = false, synced_ = false, start_on_edge_ = true;
};

}  // namespace fc
