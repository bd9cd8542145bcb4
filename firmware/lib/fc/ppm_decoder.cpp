#include "ppm_decoder.h"

#include <string.h>

namespace fc {

static_assert(proto::kRcMinChannels >= 4 && proto::kRcMinChannels <= proto::kRcChannelCount,
              "min_channels covers roll, pitch, yaw and throttle");
static_assert(proto::kRcMaxUs < proto::kRcSyncMinUs, "a channel is never a sync gap");

PpmDecoder::Result PpmDecoder::edge(uint16_t ticks, uint32_t now_ms) {
  last_ms_ = static_cast<uint16_t>(now_ms);
  if (!have_last_) {
    have_last_ = true;
    last_ticks_ = ticks;
    synced_ = start_on_edge_;
    n_ = 0;
    return kNone;
  }
  const uint16_t d = static_cast<uint16_t>(ticks - last_ticks_);  // wraps with the timer
  last_ticks_ = ticks;
  const uint16_t us = static_cast<uint16_t>((d >> 1) + (d & 1));  // 0.5 us ticks, rounded
  if (us >= proto::kRcSyncMinUs) {
    Result r = kNone;
    if (synced_) {
      const bool usable = n_ >= proto::kRcMinChannels;
      if (usable && (n_ == proto::kRcChannelCount || n_ == last_count_)) {
        memcpy(frame_, collecting_, sizeof frame_);
        // Channels the receiver does not send read as low (1000 us), like an AUX switch off.
        for (uint8_t i = n_; i < proto::kRcChannelCount; ++i) frame_[i] = 1000;
        frame_count_ = n_;
        r = kFrame;
      } else if (!usable || last_count_ != 0) {
        r = kBad;  // a first short frame only waits for confirmation
      }
      last_count_ = usable ? n_ : 0;
    }
    synced_ = true;
    n_ = 0;
    return r;
  }
  if (!synced_) return kNone;
  if (us < proto::kRcMinUs || us > proto::kRcMaxUs || n_ >= proto::kRcChannelCount) {
    synced_ = false;
    return kBad;
  }
  collecting_[n_++] = us;
  return kNone;
}

void PpmDecoder::gap() {
  have_last_ = false;
  synced_ = false;
  start_on_edge_ = true;
  n_ = 0;
  last_count_ = 0;
}

}  // namespace fc
