// Test helper: the falling-edge capture timestamps (Timer5 ticks, 0.5 us) of a PPM sum signal
// as protocol.toml [rc] describes it: a falling edge starts each channel, one more ends the
// last one, then the sync gap up to the frame period.
#pragma once
#include <stdint.h>

#include <initializer_list>
#include <vector>

#include "protocol_gen.h"

struct PpmSignal {
  uint16_t ticks = 0;   // the timer, wrapping
  uint32_t now_ms = 0;  // the clock the edges are read with
  uint32_t frame_us = proto::kRcFrameUs;

  // One frame's falling edges; the time advances to the next frame's first edge.
  std::vector<uint16_t> frame(std::initializer_list<uint16_t> us) {
    std::vector<uint16_t> edges;
    uint32_t t = 0;
    edges.push_back(ticks);
    for (uint16_t v : us) {
      t += v;
      edges.push_back(static_cast<uint16_t>(ticks + 2 * t));
    }
    const uint32_t period = t + proto::kRcSyncMinUs > frame_us ? t + proto::kRcSyncMinUs : frame_us;
    ticks = static_cast<uint16_t>(ticks + 2 * period);
    now_ms += period / 1000;
    return edges;
  }
};
