// The persistent configuration and its EEPROM image: [layout version][Config][checksum], the
// checksum being MultiWii's 0x55 + sum of the preceding bytes. A corrupt image or one of another
// layout version loads the defaults from protocol.toml, and the ConfigStatus says which.
#pragma once
#include <stdint.h>

#include "protocol_gen.h"
#include "types.h"

namespace fc {

constexpr uint8_t kConfigVersion = 1;  // bump whenever Config's layout changes

struct Config {
  proto::QhConfigOut sys;           // the QH_CONFIG fields, same layout
  Gains gains[proto::kLoopCount];   // indexed by proto::Loop
};
static_assert(sizeof(Config) == sizeof(proto::QhConfigOut) + proto::kLoopCount * sizeof(Gains),
              "Config has no padding on any target, so the image is portable");

constexpr uint16_t kConfigImageSize = sizeof(Config) + 2;

void config_defaults(Config& c);
bool sys_valid(const proto::QhConfigOut& s);   // QH_SET_CONFIG's range checks
bool gains_valid(uint8_t loop, const Gains& g);  // QH_SET_GAINS's: finite, >= 0, bounded
const proto::LoopDefaults& loop_defaults(uint8_t loop);

void config_serialize(const Config& c, uint8_t* image);
proto::ConfigStatus config_deserialize(const uint8_t* image, Config& c);

}  // namespace fc
