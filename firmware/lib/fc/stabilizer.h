// The flight controller without its hardware: state input (HIL frames or the onboard estimate),
// arming and failsafe, and the pipeline controller -> mixer that produces the motor pulses.
// firmware/src drives it from the scheduler tick; msp_handler feeds it the host's requests.
#pragma once
#include <stdint.h>

#include "config.h"
#include "controller.h"
#include "failsafe.h"
#include "protocol_gen.h"
#include "types.h"

namespace fc {

class Stabilizer {
 public:
  void begin(const Config& c, proto::ConfigStatus status, bool imu_present);

  // State input. A HIL frame is validated (false: rejected, counted, nothing changed); with
  // source mocap it supplies yaw, position and velocity only, with source onboard nothing.
  bool hil_state(const proto::QhHilStateIn& in, uint32_t now_ms);
  // The onboard estimate (roll, pitch, yaw, p, q, r of est): all of the attitude with source
  // onboard, all but yaw with mocap; ignored with hil.
  void onboard_state(const State& est);

  // Disarmed -> armed resets the integrators; false (nothing changes) without a fresh state.
  bool arm(uint32_t now_ms);
  void disarm();
  bool set_setpoint(const proto::QhSetpointIn& in);
  bool set_gains(uint8_t loop, const Gains& g);
  bool set_sys(const proto::QhConfigOut& s);  // refused while armed

  void tick(uint32_t now_ms);  // every scheduler tick: the failsafe
  bool due() const { return due_; }  // a state arrived since the last run()
  void run();                  // controller -> mixer, result in motors()
  void record_cycle(uint16_t us);

  const Config& config() const { return config_; }
  proto::ConfigStatus config_status() const { return config_status_; }
  proto::Source source() const { return static_cast<proto::Source>(config_.sys.source); }
  const State& state() const { return state_; }
  const Setpoint& setpoint() const { return setpoint_; }
  const Controller& controller() const { return controller_; }
  const Control& control() const { return control_; }
  const Motors& motors() const { return motors_; }
  bool armed() const { return armed_; }
  bool imu_present() const { return imu_present_; }
  uint8_t flags(uint32_t now_ms) const;  // proto::Flags bits
  uint32_t hil_age_ms(uint32_t now_ms) const { return link_.age_ms(now_ms); }

  Counters counters = {};

 private:
  bool state_fresh(uint32_t now_ms) const;
  float dt() const;

  Config config_ = {};
  proto::ConfigStatus config_status_ = proto::ConfigStatus::loaded;
  State state_ = {};
  Setpoint setpoint_ = {};
  Controller controller_;
  Control control_ = {};
  Motors motors_ = {};
  Failsafe link_;
  bool armed_ = false, failsafe_ = false, imu_present_ = false, due_ = false;
};

}  // namespace fc
