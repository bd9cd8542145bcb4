// A stabilizer booted from the default config with the given state and setpoint sources: the
// starting point of the tests that drive it end to end.
#pragma once
#include "config.h"
#include "stabilizer.h"

inline fc::Stabilizer make_stabilizer(proto::Source src,
                                      proto::SetpointSource sp = proto::SetpointSource::host,
                                      bool imu = true) {
  fc::Config c;
  fc::config_defaults(c);
  c.sys.source = static_cast<uint8_t>(src);
  c.sys.setpoint_source = static_cast<uint8_t>(sp);
  fc::Stabilizer s;
  s.begin(c, proto::ConfigStatus::loaded, imu);
  return s;
}

// A SET_RAW_RC of all the [rc] channels, as its payload.
inline void rc_override(fc::Stabilizer& s, const proto::SetRawRcIn& in, uint32_t now_ms) {
  s.rc_override(reinterpret_cast<const uint8_t*>(in.channel), proto::kRcChannelCount, now_ms);
}
