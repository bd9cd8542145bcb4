// The flight controller without its hardware: state input (HIL frames or the onboard estimate),
// pilot input (PPM receiver, SET_RAW_RC), arming and the failsafes, the setpoint source, and the
// pipeline controller -> mixer that produces the motor pulses. firmware/src drives it from the
// scheduler tick; msp_handler feeds it the host's requests.
//
// State source (config sys.source), per state:
//              roll, pitch, p, q, r    yaw            x, y, z, vx, vy, vz   control law runs on
//   hil        HIL frame               HIL frame      HIL frame             each HIL frame
//   mocap      IMU + filter            HIL frame      HIL frame             each IMU sample
//   onboard    IMU + filter            IMU (gyro)     x, y, vx, vy: 0;      each IMU sample
//                                                     z, vz: baro + acc
// With onboard there is no position measurement: position mode flies as attitude mode with
// level roll and pitch. Altitude is held on the barometer's estimate (altitude_estimator.h)
// when the board has one; without it the collective is the RC throttle (or hover_us).
//
// Failsafes (motors to minimum, disarm, flag failsafe; re-arming needs an explicit arm with a
// fresh input): the HIL/mocap stream silent for failsafe_ms (sources hil, mocap); no IMU sample
// for imu_timeout_ms (mocap, onboard); RC lost for loss_ms while RC is the setpoint source.
//
// Setpoint source (config sys.setpoint_source): host = QH_SETPOINT; rc = the sticks
// (rc_setpoint.h); trajectory = the waypoint table while it plays (trajectory.h), applied to the
// QH_SETPOINT, which it leaves holding the point it stopped at.
#pragma once
#include <stdint.h>

#include "config.h"
#include "controller.h"
#include "failsafe.h"
#include "ppm_decoder.h"
#include "protocol_gen.h"
#include "rc_commands.h"
#include "rc_input.h"
#include "rc_setpoint.h"
#include "trajectory.h"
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
  void onboard_state(const State& est, uint32_t now_ms);
  // The onboard altitude estimate (z, vz), used with source onboard when a barometer is present
  // and reported by MSP ALTITUDE whenever there is one.
  void onboard_altitude(int16_t z, int16_t vz);
  int16_t baro_z() const { return baro_z_; }
  int16_t baro_vz() const { return baro_vz_; }
  void set_baro_present(bool present) { baro_present_ = present; }

  // Pilot input. A PPM falling-edge capture (Timer5 ticks); rc_idle() on ticks without one.
  void rc_edge(uint16_t ticks, uint32_t now_ms);
  void rc_idle(uint32_t now_ms) { ppm_.idle(now_ms); }
  void rc_lost_edges() { ppm_.lost(); }  // the capture queue overflowed
  // SET_RAW_RC: its channels (little-endian u16s; those past the [rc] channels ignored).
  void rc_override(const uint8_t* payload, uint8_t channels, uint32_t now_ms);
  void rc_channels(uint32_t now_ms, uint16_t* out) const { rc_.channels(now_ms, out); }
  bool rc_live(uint32_t now_ms) const { return rc_.live(now_ms); }

  // Disarmed -> armed resets the integrators; false (nothing changes) without a fresh state
  // (and, when RC is the setpoint source, without live RC).
  bool arm(uint32_t now_ms);
  void disarm();
  bool set_setpoint(const proto::QhSetpointIn& in);
  bool set_gains(uint8_t loop, const Gains& g);
  bool set_sys(const proto::QhConfigOut& s);  // refused while armed
  // RESET_CONF: every setting to its factory default (refused while armed).
  bool reset_config(uint32_t now_ms);
  // SET_HEAD: the sticks' heading hold (rc setpoint source), degrees; armed only, as disarmed
  // the heading follows the vehicle.
  void set_heading(int16_t deg);
  MultiWiiSettings& multiwii() { return config_.mw; }
  // ACC_CALIBRATION: the next kMwAccCalibrationSamples IMU samples at rest set the zero; no
  // arming meanwhile. The sample that completes it returns true: the caller saves the config,
  // as MultiWii 2.4 does.
  void start_acc_calibration() { acc_cal_left_ = proto::kMwAccCalibrationSamples; }
  bool acc_calibrating() const { return acc_cal_left_ != 0; }
  bool acc_calibration_sample(const int16_t chip[3]);  // raw counts, chip axes

  // The waypoint table. Points are written in order (index <= count), not while it plays.
  bool traj_set_point(uint8_t index, const Waypoint& p);
  bool traj_start(uint32_t now_ms);  // setpoint_source trajectory and a runnable table only
  void traj_stop(uint32_t now_ms);   // holds the current point
  void traj_clear(uint32_t now_ms);
  const Trajectory& trajectory() const { return traj_; }

  void tick(uint32_t now_ms);        // every scheduler tick: the failsafes, the trajectory's end
  bool due() const { return due_; }  // a state arrived since the last run()
  void run();                        // controller -> mixer, result in motors()
  void record_cycle(uint16_t us);

  const Config& config() const { return config_; }
  proto::ConfigStatus config_status() const { return config_status_; }
  proto::Source source() const { return static_cast<proto::Source>(config_.sys.source); }
  proto::SetpointSource setpoint_source() const {
    return static_cast<proto::SetpointSource>(config_.sys.setpoint_source);
  }
  const State& state() const { return state_; }
  const Setpoint& setpoint() const { return setpoint_; }  // the host's (QH_SETPOINT)
  const Setpoint& rc_setpoint() const { return rc_sp_; }
  proto::Mode mode() const;  // the mode the controller flies
  const Controller& controller() const { return controller_; }
  const Control& control() const { return control_; }
  const Motors& motors() const { return motors_; }
  // Changes whenever motors() is assigned (a run, a disarm, a failsafe): the output stage
  // compares one byte per tick instead of four pulses.
  uint8_t motors_version() const { return motors_version_; }
  bool armed() const { return armed_; }
  bool imu_present() const { return imu_present_; }
  bool baro_present() const { return baro_present_; }
  uint8_t flags(uint32_t now_ms) const;  // proto::Flags bits
  // HIL states arrive (the hil_active flag): none older than the failsafe period
  bool hil_streaming(uint32_t now_ms) const { return link_.fresh(now_ms, config_.sys.failsafe_ms); }
  uint32_t hil_age_ms(uint32_t now_ms) const { return link_.age_ms(now_ms); }

  Counters counters = {};

 private:
  bool state_fresh(uint32_t now_ms) const;
  void trip();  // a failsafe: motors off, disarm, flag
  void rc_sample(uint32_t now_ms);
  const Setpoint* other_setpoint(Setpoint& alt);
  float dt() const;
  void set_motors(const Motors& m) {
    motors_ = m;
    ++motors_version_;
  }

  Config config_ = {};
  proto::ConfigStatus config_status_ = proto::ConfigStatus::loaded;
  State state_ = {};
  Setpoint setpoint_ = {}, rc_sp_ = {};
  Controller controller_;
  Control control_ = {};
  Motors motors_ = {};
  uint8_t motors_version_ = 0;
  Failsafe link_, imu_link_;
  PpmDecoder ppm_;
  RcInput rc_;
  RcCommands rc_commands_;
  RcSetpoint rc_map_;
  Trajectory traj_;
  uint32_t now_ms_ = 0;                        // the latest tick's time
  proto::Mode flown_ = proto::Mode::attitude;  // the mode of the last run()
  bool armed_ = false, failsafe_ = false, imu_present_ = false, due_ = false;
  bool baro_present_ = false;
  int16_t baro_z_ = 0, baro_vz_ = 0;
  uint16_t acc_cal_left_ = 0;
  int32_t acc_cal_sum_[3] = {};
};

}  // namespace fc
