#include "stabilizer.h"

#include "fastmath.h"
#include "hil_state.h"
#include "mixer.h"

namespace fc {

void Stabilizer::begin(const Config& c, proto::ConfigStatus status, bool imu_present) {
  config_ = c;
  config_status_ = status;
  imu_present_ = imu_present;
  for (uint8_t i = 0; i < proto::kLoopCount; ++i) controller_.configure(i, config_.gains[i], dt());
  motors_ = motors_off(config_.sys.motor_min_us);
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

void Stabilizer::onboard_state(const State& est) {
  if (source() == proto::Source::hil) return;
  state_.roll = est.roll, state_.pitch = est.pitch;
  state_.p = est.p, state_.q = est.q, state_.r = est.r;
  if (source() == proto::Source::onboard) state_.yaw = est.yaw;
  due_ = true;
}

bool Stabilizer::state_fresh(uint32_t now_ms) const {
  const bool link = link_.fresh(now_ms, config_.sys.failsafe_ms);
  switch (source()) {
    case proto::Source::hil: return link;
    case proto::Source::mocap: return link && imu_present_;
    case proto::Source::onboard: return imu_present_;
  }
  return false;
}

bool Stabilizer::arm(uint32_t now_ms) {
  if (armed_) return true;  // a repeated ARM must not reset the integrators in flight
  if (!state_fresh(now_ms)) return false;
  controller_.reset();
  armed_ = true;
  failsafe_ = false;
  return true;
}

void Stabilizer::disarm() {
  armed_ = false;
  motors_ = motors_off(config_.sys.motor_min_us);
}

bool Stabilizer::set_setpoint(const proto::QhSetpointIn& in) {
  if (in.mode > static_cast<uint8_t>(proto::Mode::position) || in.yaw < -kPiLsb ||
      in.yaw > kPiLsb || in.roll < -kHalfPiLsb || in.roll > kHalfPiLsb ||
      in.pitch < -kHalfPiLsb || in.pitch > kHalfPiLsb) {
    return false;
  }
  const proto::Mode mode = static_cast<proto::Mode>(in.mode);
  if (mode == proto::Mode::position && setpoint_.mode != mode) controller_.reset_position();
  setpoint_ = Setpoint{mode, in.x, in.y, in.z, in.yaw, in.roll, in.pitch};
  return true;
}

bool Stabilizer::set_gains(uint8_t loop, const Gains& g) {
  if (!gains_valid(loop, g)) return false;
  config_.gains[loop] = g;
  controller_.configure(loop, g, dt());
  return true;
}

bool Stabilizer::set_sys(const proto::QhConfigOut& s) {
  if (armed_ || !sys_valid(s)) return false;
  const bool new_rate = s.source != config_.sys.source;
  config_.sys = s;
  if (new_rate) {
    for (uint8_t i = 0; i < proto::kLoopCount; ++i) {
      controller_.configure(i, config_.gains[i], dt());
    }
  }
  motors_ = motors_off(s.motor_min_us);
  return true;
}

void Stabilizer::tick(uint32_t now_ms) {
  if (source() == proto::Source::onboard || !link_.expired(now_ms, config_.sys.failsafe_ms)) return;
  disarm();
  failsafe_ = true;
  due_ = false;
  ++counters.failsafe_count;
}

void Stabilizer::run() {
  due_ = false;
  control_ = controller_.update(state_, setpoint_, config_.sys.hover_us);
  motors_ = armed_ ? mix(control_, config_.sys.motor_idle_us, config_.sys.motor_max_us)
                   : motors_off(config_.sys.motor_min_us);
}

void Stabilizer::record_cycle(uint16_t us) {
  counters.cycle_us = us;
  if (us > counters.cycle_max_us) counters.cycle_max_us = us;
}

uint8_t Stabilizer::flags(uint32_t now_ms) const {
  using proto::Flags;
  const bool position = setpoint_.mode == proto::Mode::position;
  return static_cast<uint8_t>(armed_ << static_cast<uint8_t>(Flags::armed) |
                              link_.fresh(now_ms, config_.sys.failsafe_ms)
                                  << static_cast<uint8_t>(Flags::hil_active) |
                              failsafe_ << static_cast<uint8_t>(Flags::failsafe) |
                              position << static_cast<uint8_t>(Flags::position_mode) |
                              imu_present_ << static_cast<uint8_t>(Flags::imu_present));
}

float Stabilizer::dt() const {
  return source() == proto::Source::hil ? 1.0f / proto::kHilRateHz : 1.0f / proto::kOnboardRateHz;
}

}  // namespace fc
