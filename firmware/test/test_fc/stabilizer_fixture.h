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
