#include "stabilizer.h"

#include <string.h>

#include "fastmath.h"
#include "hil_state.h"
#include "mixer.h"

namespace fc {

void Stabilizer::begin(const Config& c, proto::ConfigStatus status, bool imu_present) {
  config_ = c;
  config_status_ = status;
  imu_present_ = imu_present;
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) controller_.configure(i, config_.gains[i], dt());
  set_motors(motors_off(config_.sys.motor_min_us));
}

bool Stabilizer::hil_state(const proto::QhHilStateIn& in, uint32_t now_ms) {
  State s;
  if (!hil_decode(in, s)) {
    ++counters.rx_bad_value;
    return false;
  }
  ++counters.hil_frames;
  counters.last_seq = in.seq;
  switch (source()) {
    case proto::Source::hil:
      state_ = s;
      due_ = true;
      break;
    case proto::Source::mocap:  // the onboard estimate keeps roll, pitch and the rates
      state_.yaw = s.yaw;
      state_.x = s.x, state_.y = s.y, state_.z = s.z;
      state_.vx = s.vx, state_.vy = s.vy, state_.vz = s.vz;
      break;
    case proto::Source::onboard:
      return true;
  }
  link_.feed(now_ms);
  return true;
}

void Stabilizer::onboard_state(const State& est, uint32_t now_ms) {
  if (source() == proto::Source::hil) return;
  state_.roll = est.roll, state_.pitch = est.pitch;
  state_.p = est.p, state_.q = est.q, state_.r = est.r;
  if (source() == proto::Source::onboard) state_.yaw = est.yaw;
  imu_link_.feed(now_ms);
  due_ = true;
}

void Stabilizer::onboard_altitude(int16_t z, int16_t vz) {
  baro_z_ = z;
  baro_vz_ = vz;
  if (source() != proto::Source::onboard || !baro_present_) return;
  state_.z = z;
  state_.vz = vz;
}

void Stabilizer::rc_edge(uint16_t ticks, uint32_t now_ms) {
  switch (ppm_.edge(ticks, now_ms)) {
    case PpmDecoder::kFrame:
      ++counters.rc_frames;
      // A receiver (re)appearing under a SET_RAW_RC stream: its switches are not edges.
      if (rc_.receiver(ppm_.channels(), now_ms)) rc_commands_.lost();
      rc_sample(now_ms);
      break;
    case PpmDecoder::kBad:
      ++counters.rc_bad_frames;
      break;
    case PpmDecoder::kNone:
      break;
  }
}

void Stabilizer::rc_override(const uint8_t* payload, uint8_t channels, uint32_t now_ms) {
  uint16_t ch[proto::kRcChannelCount] = {};  // a channel not carried stays the receiver's
  if (channels > proto::kRcChannelCount) channels = proto::kRcChannelCount;
  memcpy(ch, payload, 2u * channels);  // little-endian u16s, as the wire
  rc_.override(ch, now_ms);
  rc_sample(now_ms);
}

// A new RC sample: the pilot's commands, then (RC flying) the setpoint.
void Stabilizer::rc_sample(uint32_t now_ms) {
  uint16_t ch[proto::kRcChannelCount];
  rc_.channels(now_ms, ch);
  const uint8_t act = rc_commands_.update(ch, now_ms, config_.mw.box[0]);
  if (act & kRcDisarm) {
    disarm();
  } else if (act & kRcArm) {
    arm(now_ms);
  }
  if (act & kRcTrajStop) traj_stop(now_ms);
  if (act & kRcTrajStart) traj_start(now_ms);
  if (!armed_) rc_map_.reset(state_);  // heading and anchor follow the vehicle on the ground
  if (setpoint_source() == proto::SetpointSource::rc) {
    rc_map_.update(ch, state_, now_ms, source() != proto::Source::onboard || baro_present_,
                   config_.sys.motor_idle_us, config_.sys.motor_max_us, rc_sp_);
  }
}

bool Stabilizer::state_fresh(uint32_t now_ms) const {
  const bool link = link_.fresh(now_ms, config_.sys.failsafe_ms);
  const bool imu = imu_present_ && imu_link_.fresh(now_ms, proto::kImuTimeoutMs);
  switch (source()) {
    case proto::Source::hil:
      return link;
    case proto::Source::mocap:
      return link && imu;
    case proto::Source::onboard:
      return imu;
  }
  return false;
}

bool Stabilizer::arm(uint32_t now_ms) {
  if (armed_) return true;  // a repeated ARM must not reset the integrators in flight
  if (!state_fresh(now_ms) || acc_calibrating()) return false;
  if (setpoint_source() == proto::SetpointSource::rc && !rc_.live(now_ms)) return false;
  controller_.reset();
  rc_map_.reset(state_);
  armed_ = true;
  failsafe_ = false;
  return true;
}

void Stabilizer::disarm() {
  armed_ = false;
  set_motors(motors_off(config_.sys.motor_min_us));
  traj_stop(now_ms_);  // re-arming must not resume a table halfway
}

void Stabilizer::trip() {
  disarm();
  failsafe_ = true;
  due_ = false;
  ++counters.failsafe_count;
}

bool Stabilizer::set_setpoint(const proto::QhSetpointIn& in) {
  if (in.mode > static_cast<uint8_t>(proto::Mode::position) || in.yaw < -kPiLsb ||
      in.yaw > kPiLsb || in.roll < -kHalfPiLsb || in.roll > kHalfPiLsb || in.pitch < -kHalfPiLsb ||
      in.pitch > kHalfPiLsb) {
    return false;
  }
  setpoint_ =
      Setpoint{static_cast<proto::Mode>(in.mode), in.x, in.y, in.z, in.yaw, in.roll, in.pitch, 0};
  return true;
}

bool Stabilizer::set_gains(uint8_t loop, const Gains& g) {
  if (!gains_valid(loop, g)) return false;
  config_.gains[loop] = g;
  controller_.configure(loop, g, dt());
  return true;
}

bool Stabilizer::reset_config(uint32_t now_ms) {
  if (armed_) return false;
  Config d;
  config_defaults(d);
  traj_clear(now_ms);
  set_sys(d.sys);  // valid by construction
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) set_gains(i, d.gains[i]);
  config_ = d;
  return true;
}

void Stabilizer::set_heading(int16_t deg) {
  int32_t lsb = static_cast<int32_t>(deg % 360) * kPiLsb / 180;  // within +-2 pi
  if (lsb > kPiLsb) lsb -= 2 * kPiLsb;
  if (lsb < -kPiLsb) lsb += 2 * kPiLsb;
  rc_map_.set_heading(static_cast<int16_t>(lsb));
}

bool Stabilizer::acc_calibration_sample(const int16_t chip[3]) {
  if (!acc_cal_left_) return false;
  if (acc_cal_left_ == proto::kMwAccCalibrationSamples) {
    for (int32_t& s : acc_cal_sum_) s = 0;
  }
  for (uint8_t i = 0; i < 3; ++i) acc_cal_sum_[i] += chip[i];
  if (--acc_cal_left_) return false;
  // The mean at rest, less 1 g on the chip's z (up): a level board then reads (0, 0, 1 g).
  constexpr int32_t n = proto::kMwAccCalibrationSamples;
  for (uint8_t i = 0; i < 3; ++i) {
    const int32_t mean = (acc_cal_sum_[i] + (acc_cal_sum_[i] >= 0 ? n / 2 : -n / 2)) / n;
    config_.mw.acc_zero[i] = static_cast<int16_t>(mean - (i == 2 ? proto::kMwAcc1g : 0));
  }
  return true;
}

bool Stabilizer::set_sys(const proto::QhConfigOut& s) {
  if (armed_ || !sys_valid(s)) return false;
  const bool new_source = s.source != config_.sys.source;
  if (s.setpoint_source != config_.sys.setpoint_source) traj_stop(now_ms_);
  config_.sys = s;
  if (new_source) {
    for (uint8_t i = 0; i < proto::kLoopCount; ++i) {
      controller_.configure(i, config_.gains[i], dt());
    }
    // Nothing measured by the old source may linger: the new one must deliver afresh.
    state_ = State{};
    link_ = Failsafe{};
    imu_link_ = Failsafe{};
    due_ = false;
  }
  set_motors(motors_off(s.motor_min_us));
  return true;
}

bool Stabilizer::traj_set_point(uint8_t index, const Waypoint& p) {
  TrajectoryTable& t = config_.trajectory;
  if (traj_.running() || index > t.count || index >= proto::kTrajectoryPoints ||
      !waypoint_valid(p)) {
    return false;
  }
  t.point[index] = p;
  if (index == t.count) ++t.count;
  return true;
}

bool Stabilizer::traj_start(uint32_t now_ms) {
  if (setpoint_source() != proto::SetpointSource::trajectory) return false;
  return traj_.start(config_.trajectory, now_ms);
}

void Stabilizer::traj_stop(uint32_t now_ms) {
  if (traj_.state() == proto::TrajState::idle) return;
  traj_.at(config_.trajectory, now_ms, setpoint_);  // the host setpoint holds where it was
  traj_.stop();
}

void Stabilizer::traj_clear(uint32_t now_ms) {
  traj_stop(now_ms);
  config_.trajectory.count = 0;
}

// Every tick: an inactive input costs a flag test. The HIL link is only fed with sources hil
// and mocap, the IMU's only with mocap and onboard, and a source switch resets both.
void Stabilizer::tick(uint32_t now_ms) {
  now_ms_ = now_ms;
  if (link_.expired(now_ms, config_.sys.failsafe_ms)) trip();
  if (imu_link_.expired(now_ms, proto::kImuTimeoutMs)) trip();
  if (rc_.receiver_expired(now_ms)) rc_commands_.lost();  // its switches: unknown
  if (rc_.expired(now_ms)) {
    rc_commands_.lost();
    if (setpoint_source() == proto::SetpointSource::rc) trip();
  }
  if (traj_.running() && traj_.past_end(now_ms)) {
    traj_.at(config_.trajectory, now_ms, setpoint_);  // finished: the last point is held
  }
}

proto::Mode Stabilizer::mode() const {
  if (source() == proto::Source::onboard) return proto::Mode::attitude;
  return setpoint_source() == proto::SetpointSource::rc ? rc_sp_.mode : setpoint_.mode;
}

// The setpoint of any source but the host's, or for source onboard; out of line, so the HIL
// path (host setpoints) pays two compares for it.
__attribute__((noinline)) const Setpoint* Stabilizer::other_setpoint(Setpoint& alt) {
  const Setpoint* sp = &setpoint_;
  if (setpoint_source() == proto::SetpointSource::rc) {
    sp = &rc_sp_;
  } else if (traj_.running()) {
    if (traj_.past_end(now_ms_)) {
      traj_.at(config_.trajectory, now_ms_, setpoint_);  // finished: the last point is held
    } else {
      alt = setpoint_;
      traj_.at(config_.trajectory, now_ms_, alt);
      sp = &alt;
    }
  }
  if (source() == proto::Source::onboard) {  // no position; altitude only with a barometer
    if (sp != &alt) alt = *sp;
    if (alt.mode == proto::Mode::position) alt.roll = alt.pitch = 0;
    alt.mode = proto::Mode::attitude;
    if (!alt.collective_us && !baro_present_) alt.collective_us = config_.sys.hover_us;
    sp = &alt;
  }
  return sp;
}

void Stabilizer::run() {
  due_ = false;
  Setpoint alt;
  const Setpoint* sp = &setpoint_;
  if (config_.sys.setpoint_source != static_cast<uint8_t>(proto::SetpointSource::host) ||
      config_.sys.source == static_cast<uint8_t>(proto::Source::onboard)) {
    sp = other_setpoint(alt);
  }
  if (sp->mode != flown_) {
    // Entering position mode starts the outer loops afresh.
    if (sp->mode == proto::Mode::position) controller_.reset_position();
    flown_ = sp->mode;
  }
  control_ = controller_.update(state_, *sp, config_.sys.hover_us);
  if (armed_) {
    mix(control_, config_.sys.motor_idle_us, config_.sys.motor_max_us, motors_);
    ++motors_version_;
  } else {
    set_motors(motors_off(config_.sys.motor_min_us));
  }
}

void Stabilizer::record_cycle(uint16_t us) {
  counters.cycle_us = us;
  if (us > counters.cycle_max_us) counters.cycle_max_us = us;
}

uint8_t Stabilizer::flags(uint32_t now_ms) const {
  using proto::Flags;
  const bool position = mode() == proto::Mode::position;
  return static_cast<uint8_t>(armed_ << static_cast<uint8_t>(Flags::armed) |
                              hil_streaming(now_ms) << static_cast<uint8_t>(Flags::hil_active) |
                              failsafe_ << static_cast<uint8_t>(Flags::failsafe) |
                              position << static_cast<uint8_t>(Flags::position_mode) |
                              imu_present_ << static_cast<uint8_t>(Flags::imu_present) |
                              rc_.live(now_ms) << static_cast<uint8_t>(Flags::rc_live) |
                              traj_.running() << static_cast<uint8_t>(Flags::trajectory));
}

float Stabilizer::dt() const {
  return source() == proto::Source::hil ? 1.0f / proto::kHilRateHz : 1.0f / proto::kOnboardRateHz;
}

}  // namespace fc
