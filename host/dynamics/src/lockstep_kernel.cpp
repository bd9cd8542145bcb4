#include "quadhil/lockstep_kernel.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "quadhil/attitude.hpp"
#include "quadhil/csv_cells.hpp"

namespace quadhil {
namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

StateVector state_vector(const State& s) {
  const Ypr a = ypr_from_quat(s.quat);
  return {s.pos.x, s.pos.y, s.pos.z, s.vel.x,   s.vel.y,   s.vel.z,
          a.roll,  a.pitch, a.yaw,   s.rates.x, s.rates.y, s.rates.z};
}

void append_cells(std::string& out, const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    out += ',';
    append_g(out, v[i], 6);
  }
}

}  // namespace

LockstepKernel::LockstepKernel(Plant& plant, KernelConfig config, const StateVector& state,
                               std::uint8_t seq)
    : state(state), seq(seq), plant_(plant), cfg_(std::move(config)) {
  empty_telemetry_.assign(cfg_.telemetry.columns.size(), ',');
}

void LockstepKernel::set_noise(std::vector<double> imu, std::vector<double> baro) {
  imu_noise_ = std::move(imu);
  baro_noise_ = std::move(baro);
}

LockstepKernel::Stop LockstepKernel::run(long k0, long k1, const std::string& first_bytes,
                                         const std::string& setpoint_cells) {
  const std::size_t n = k1 > k0 ? static_cast<std::size_t>(k1 - k0) : 0;
  if ((cfg_.has_imu && imu_noise_.size() != n * cfg_.imu.draws()) ||
      (cfg_.has_baro && baro_noise_.size() != n * cfg_.baro.draws()))
    throw std::invalid_argument("set_noise: not one set of draws per step of the run");
  std::uint8_t rx[4096];
  for (long k = k0; k < k1; ++k) {
    const double t = static_cast<double>(k) * cfg_.dt;
    data_.clear();
    if (k == k0) data_ = first_bytes;
    pending_.push_back(state);
    if (cfg_.has_cut && t >= cfg_.cut_t) {
      pending_.clear();
    } else if (pending_.size() > cfg_.delay_steps) {
      sent = pending_.front();
      pending_.pop_front();
      if (!encode_hil_frame(cfg_.hil, sent, seq, data_)) return Stop::kOutOfRange;
      seq = static_cast<std::uint8_t>(seq + 1);
    }
    if (k % cfg_.telemetry_every == 0) data_ += cfg_.telemetry_request;

    const double a = now_s();
    if (!feed_sensors(static_cast<std::size_t>(k - k0))) return Stop::kEmulatorError;
    std::array<double, 4> motors{};
    emulator_status = cfg_.emulator.step_io(cfg_.emulator.handle, cfg_.cycles, 0,
                                            reinterpret_cast<const std::uint8_t*>(data_.data()),
                                            data_.size(), motors.data());
    if (emulator_status != 0) return Stop::kEmulatorError;
    frames_.clear();
    while (std::size_t n = cfg_.emulator.uart_read(cfg_.emulator.handle, 0, rx, sizeof rx))
      reader.feed(rx, n, frames_);
    route(frames_);
    if (!bad_payload.empty()) return Stop::kBadTelemetry;

    const double b = now_s();
    double top = motors[0];  // numpy's max: a NaN pulse is the maximum
    for (double m : motors) top = (std::isnan(m) || m > top) ? m : top;
    resting = top <= cfg_.motor_min_us;
    if (!resting) {
      plant_.step(motors, cfg_.dt);
      state = state_vector(plant_.body().state());
    }
    const double c = now_s();
    board_s += b - a;
    vehicle_s += c - b;

    last_t = t + cfg_.dt;
    append_g(rows_, last_t, 10);
    append_cells(rows_, state.data(), state.size());
    rows_ += setpoint_cells;
    const Wrench& w = plant_.wrench_measured();
    const double wrench[6] = {w.force.x, w.force.y, w.force.z, w.moment.x, w.moment.y, w.moment.z};
    append_cells(rows_, wrench, 6);
    append_cells(rows_, motors.data(), motors.size());
    if (fresh) {
      append_telemetry_cells(cfg_.telemetry, telemetry, rows_);
      fresh = false;
    } else {
      rows_ += empty_telemetry_;
    }
    rows_ += "\r\n";
    ++rows;
    steps = k + 1;
  }
  return Stop::kDone;
}

// The chips' inputs for the coming step from the plant as it is now; on the stand only
// gravity acts, whatever the free body's acceleration says.
bool LockstepKernel::feed_sensors(std::size_t i) {
  const State& s = plant_.body().state();
  if (cfg_.has_imu) {
    const Vec3 zero{0.0, 0.0, 0.0};
    const ImuReading r = imu_reading(cfg_.imu, s.quat, resting ? zero : s.rates,
                                     resting ? zero : plant_.body().acceleration().linear,
                                     imu_noise_.data() + i * cfg_.imu.draws());
    emulator_status = cfg_.emulator.mpu6050_set(cfg_.emulator.handle, r.gyro.data(), r.acc.data(),
                                                cfg_.imu.temp_c);
    if (emulator_status != 0) return false;
  }
  if (cfg_.has_baro) {
    emulator_status = cfg_.emulator.ms5611_set(
        cfg_.emulator.handle,
        baro_pressure(cfg_.baro, s.pos.z, baro_noise_.data() + i * cfg_.baro.draws()),
        cfg_.baro.temp_c);
    if (emulator_status != 0) return false;
  }
  return true;
}

void LockstepKernel::route(std::vector<MspFrame>& frames) {
  for (auto& f : frames) {
    if (f.direction == '>' && f.cmd == cfg_.telemetry.id) {
      if (f.payload.size() != cfg_.telemetry.size) {
        bad_payload = std::move(f.payload);
        return;
      }
      telemetry = std::move(f.payload);
      fresh = has_telemetry = true;
    } else {
      unmatched_.push_back(std::move(f));
    }
  }
}

std::string LockstepKernel::take_rows() { return std::exchange(rows_, {}); }

std::vector<MspFrame> LockstepKernel::take_unmatched() { return std::exchange(unmatched_, {}); }

}  // namespace quadhil
