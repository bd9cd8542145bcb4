// The emulated closed loop's per-step sequence in native code, for runs of steps that need no
// Python hook (quadhil/loop/native.py says which runs qualify and hands over the segments
// between the events Python must see: setpoint changes and progress reports). Per step, as
// quadhil/loop/core.py ClosedLoop.run does it: the HIL frame of the state through the link
// latency and cut, the telemetry poll, the board's own sensors from the plant (MPU-6050,
// MS5611: onboard_sensors.hpp), the emulator's step (through the function addresses of the
// loaded libquademu, so one copy of the emulator is in the process), the board's replies
// parsed, the plant's step unless it rests disarmed, and the log row.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "quadhil/hil_frame.hpp"
#include "quadhil/msp_reader.hpp"
#include "quadhil/onboard_sensors.hpp"
#include "quadhil/plant.hpp"
#include "quadhil/telemetry_cells.hpp"

extern "C" {
#include "quademu.h"
}

namespace quadhil {

struct EmulatorEntry {
  qe_t* handle = nullptr;
  decltype(&qe_step_io) step_io = nullptr;
  decltype(&qe_uart_read) uart_read = nullptr;
  decltype(&qe_mpu6050_set) mpu6050_set = nullptr;
  decltype(&qe_ms5611_set) ms5611_set = nullptr;
};

struct KernelConfig {
  EmulatorEntry emulator;
  std::uint64_t cycles = 0;  // per step
  double dt = 0.0;           // [s]
  long telemetry_every = 1;  // a poll on every step k with k % telemetry_every == 0
  std::string telemetry_request;
  std::size_t delay_steps = 0;  // link latency in whole steps
  bool has_cut = false;         // the HIL stream stops for good at cut_t
  double cut_t = 0.0;
  double motor_min_us = 0.0;  // all pulses at or below it: the plant rests on the stand
  HilFrameLayout hil;
  TelemetryLayout telemetry;
  bool has_imu = false, has_baro = false;  // the chips fed from the plant before every step
  ImuModelParams imu;
  BaroModelParams baro;
};

class LockstepKernel {
 public:
  enum class Stop { kDone, kOutOfRange, kEmulatorError, kBadTelemetry };

  LockstepKernel(Plant& plant, KernelConfig config, const StateVector& state, std::uint8_t seq);

  // Steps k0..k1-1 with the setpoint's log cells fixed (",mode,x,..."); first_bytes go to the
  // board ahead of step k0's frames (a changed setpoint). Stops early at a step the Python side
  // must finish (see Stop); that step's row is not written. Throws what Plant::step throws.
  Stop run(long k0, long k1, const std::string& first_bytes, const std::string& setpoint_cells);
  // The sensors' standard normal draws for the next run's steps, in the order the Python
  // models draw them: per step the IMU's draws() values, and the barometer's.
  void set_noise(std::vector<double> imu, std::vector<double> baro);

  // What the loop leaves for Python: rows since the last take, frames other than telemetry.
  std::string take_rows();
  std::vector<MspFrame> take_unmatched();

  StateVector state;  // the state vector after the last step
  bool resting = true;
  std::uint8_t seq;                       // the next HIL frame's sequence number
  long steps = 0;                         // steps completed in all
  long rows = 0;                          // rows completed in all
  double last_t = 0.0;                    // the last row's time
  double board_s = 0.0, vehicle_s = 0.0;  // wall time in the emulator and in the plant
  MspReader reader;
  std::string telemetry;  // the newest telemetry payload
  bool fresh = false;     // it arrived since the last row
  bool has_telemetry = false;
  // Why the last run stopped early: the frame's state, the emulator's status, the payload.
  StateVector sent{};
  int emulator_status = 0;
  std::string bad_payload;

 private:
  void route(std::vector<MspFrame>& frames);
  bool feed_sensors(std::size_t i);  // i: the step's index in the run

  Plant& plant_;
  KernelConfig cfg_;
  std::deque<StateVector> pending_;
  std::string rows_;
  std::vector<MspFrame> unmatched_;
  std::vector<MspFrame> frames_;
  std::string data_;
  std::string empty_telemetry_;
  std::vector<double> imu_noise_, baro_noise_;
};

}  // namespace quadhil
