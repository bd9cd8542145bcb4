#include "trajectory.h"

#include "fastmath.h"

namespace fc {
namespace {

constexpr uint8_t kMsPerTick = 10;  // the time field's unit
static_assert(proto::kLsbTime == 0.01f, "trajectory times are in 10 ms");

uint32_t ms(uint16_t t) { return static_cast<uint32_t>(t) * kMsPerTick; }

// a + (b - a) * f, f in Q15 (0..32767): |b - a| <= 65534 keeps the product inside int32.
int16_t lerp(int16_t a, int32_t diff, int16_t f) { return sat16(a + round_q15(diff * f)); }

}  // namespace

bool waypoint_valid(const Waypoint& p) {
  return p.yaw >= -kPiLsb && p.yaw <= kPiLsb && p.x != INT16_MIN && p.y != INT16_MIN &&
         p.z != INT16_MIN && p.interp <= static_cast<uint8_t>(proto::Interp::linear);
}

bool table_valid(const TrajectoryTable& t) {
  if (t.count > proto::kTrajectoryPoints) return false;
  for (uint8_t i = 0; i < t.count; ++i) {
    if (!waypoint_valid(t.point[i])) return false;
  }
  return true;
}

bool table_runnable(const TrajectoryTable& t) {
  if (t.count == 0 || !table_valid(t)) return false;
  for (uint8_t i = 1; i < t.count; ++i) {
    if (t.point[i].t <= t.point[i - 1].t) return false;
  }
  return true;
}

bool Trajectory::start(const TrajectoryTable& t, uint32_t now_ms) {
  if (!table_runnable(t)) return false;
  start_ms_ = now_ms;
  end_ms_ = ms(t.point[t.count - 1].t);
  seg_ = 0;
  state_ = proto::TrajState::running;
  return true;
}

void Trajectory::at(const TrajectoryTable& t, uint32_t now_ms, Setpoint& sp) {
  if (state_ == proto::TrajState::idle || t.count == 0) return;
  const uint32_t e = now_ms - start_ms_;
  if (state_ == proto::TrajState::running) {
    while (seg_ + 1 < t.count && e >= ms(t.point[seg_ + 1].t)) ++seg_;
    if (seg_ == 0 && e < ms(t.point[0].t)) return;  // before the first point
  }
  const Waypoint& p = t.point[seg_];
  if (seg_ + 1 >= t.count || state_ == proto::TrajState::finished) {
    state_ = proto::TrajState::finished;
    sp.x = p.x, sp.y = p.y, sp.z = p.z, sp.yaw = p.yaw;
    return;
  }
  if (p.interp == static_cast<uint8_t>(proto::Interp::step)) {
    sp.x = p.x, sp.y = p.y, sp.z = p.z, sp.yaw = p.yaw;
    return;
  }
  const Waypoint& q = t.point[seg_ + 1];
  // One division per call: the Q15 fraction of the segment, at most 655 s long (den <= 2^16
  // after the shifts, so num << 15 fits).
  uint32_t num = e - ms(p.t), den = ms(q.t) - ms(p.t);
  while (den > 0xFFFF) {
    num >>= 1;
    den >>= 1;
  }
  const uint32_t q15 = (num << 15) / den;  // the shifts may round num up to den
  const int16_t f = static_cast<int16_t>(q15 > INT16_MAX ? INT16_MAX : q15);
  sp.x = lerp(p.x, static_cast<int32_t>(q.x) - p.x, f);
  sp.y = lerp(p.y, static_cast<int32_t>(q.y) - p.y, f);
  sp.z = lerp(p.z, static_cast<int32_t>(q.z) - p.z, f);
  const int32_t dyaw = wrap_pi(static_cast<int32_t>(q.yaw) - p.yaw);
  sp.yaw = static_cast<int16_t>(wrap_pi(p.yaw + round_q15(dyaw * f)));
}

uint16_t Trajectory::elapsed(uint32_t now_ms) const {
  if (state_ == proto::TrajState::idle) return 0;
  const uint32_t t = (now_ms - start_ms_) / kMsPerTick;
  return t > UINT16_MAX ? UINT16_MAX : static_cast<uint16_t>(t);
}

}  // namespace fc
