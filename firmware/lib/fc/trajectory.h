// The preprogrammed trajectory: a table of up to kTrajectoryPoints waypoints (QH_TRAJ_* messages,
// kept in the EEPROM config image), played against the clock once started.
//   - point i: time offset t from the start (10 ms units), x, y, z, yaw (wire units), interp.
//     Times must increase strictly from point to point; a table needs one point to start.
//   - before point 0's time the setpoint is left as it was (the host's QH_SETPOINT).
//   - from point i's time to point i+1's: step holds point i; linear ramps from point i to
//     point i+1 (yaw the short way round, across +-pi).
//   - from the last point's time on the last point is held and the play is finished.
// The table supplies x, y, z and yaw; the mode, roll and pitch stay those of the setpoint it is
// applied to, so a table drives position mode (x, y, z, yaw) or attitude mode (z, yaw).
#pragma once
#include <stdint.h>

#include "protocol_gen.h"
#include "types.h"

namespace fc {

struct __attribute__((packed)) Waypoint {
  uint16_t t;  // 10 ms (proto::kLsbTime s)
  int16_t x, y, z, yaw;
  uint8_t interp;  // proto::Interp
};

struct __attribute__((packed)) TrajectoryTable {
  uint8_t count;
  Waypoint point[proto::kTrajectoryPoints];
};
static_assert(sizeof(Waypoint) == 11 &&
                  sizeof(TrajectoryTable) == 1 + 11 * proto::kTrajectoryPoints,
              "the table is its own EEPROM image section: no padding");

bool waypoint_valid(const Waypoint& p);         // yaw within +-pi, no INT16_MIN, known interp
bool table_valid(const TrajectoryTable& t);     // count in range, every point valid
bool table_runnable(const TrajectoryTable& t);  // valid, >= 1 point, times strictly increasing

class Trajectory {
 public:
  bool start(const TrajectoryTable& t, uint32_t now_ms);  // false (nothing changes): not runnable
  void stop() { state_ = proto::TrajState::idle; }
  // Writes the table's x, y, z, yaw at now into sp (left alone before point 0's time). Past the
  // last point's time: the last point, and the play is finished.
  void at(const TrajectoryTable& t, uint32_t now_ms, Setpoint& sp);
  // The play has reached the last point's time (checked every tick; at() then finishes it).
  bool past_end(uint32_t now_ms) const { return now_ms - start_ms_ >= end_ms_; }

  bool running() const { return state_ == proto::TrajState::running; }
  proto::TrajState state() const { return state_; }
  uint8_t segment() const { return seg_; }
  uint16_t elapsed(uint32_t now_ms) const;  // 10 ms, saturated; 0 when idle

 private:
  uint32_t start_ms_ = 0, end_ms_ = 0;
  uint8_t seg_ = 0;
  proto::TrajState state_ = proto::TrajState::idle;
};

}  // namespace fc
