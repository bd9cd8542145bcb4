#include "controller.h"

#include "altitude_controller.h"
#include "attitude_controller.h"
#include "position_controller.h"

namespace fc {

void Controller::configure(uint8_t loop, const Gains& g, float dt) {
  using namespace proto;
  switch (loop) {
    case kLoopRoll:
    case kLoopPitch:
    case kLoopYaw:
      pid_[loop].configure(g, dt, kLsbAngle, kLsbRate, kLsbUs);
      break;
    case kLoopAlt:
      pid_[loop].configure(g, dt, kLsbPos, kLsbVel, kLsbUs);
      break;
    default:
      pid_[loop].configure(g, dt, kLsbPos, kLsbVel, kLsbAngle);
      break;  // position: -> tilt
  }
}

void Controller::reset() {
  for (Pid& p : pid_) p.reset();
}

void Controller::reset_position() {
  pid_[proto::kLoopPosX].reset();
  pid_[proto::kLoopPosY].reset();
}

Control Controller::update(const State& s, const Setpoint& sp, uint16_t hover_us) {
  target_.yaw = sp.yaw;
  target_.z = sp.z;
  if (sp.mode == proto::Mode::position) {
    position_control(pid_[proto::kLoopPosX], pid_[proto::kLoopPosY], s, sp, target_);
  } else {
    target_.roll = sp.roll;
    target_.pitch = sp.pitch;
  }
  Control u;
  attitude_control(pid_[proto::kLoopRoll], pid_[proto::kLoopPitch], pid_[proto::kLoopYaw], s,
                   target_, u);
  if (sp.collective_us) {  // no altitude measurement: the collective is commanded directly
    pid_[proto::kLoopAlt].reset();
    u.uz = static_cast<int16_t>(sp.collective_us);
  } else {
    u.uz = altitude_control(pid_[proto::kLoopAlt], s, target_.z, hover_us);
  }
  return u;
}

}  // namespace fc
