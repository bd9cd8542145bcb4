// Sensor model of a six-axis load cell and its acquisition chain.
//
// Every 1/rate_hz the true wrench is sampled; bias and white Gaussian noise (seeded) are
// added per channel and the sum goes through a first-order low-pass (cut-off lowpass_hz,
// discretized exactly at the sample rate; lowpass_hz = +inf passes samples through):
//   y_k = y_{k-1} + a (w_k + bias + noise_k - y_{k-1}),   a = 1 - exp(-2 pi lowpass_hz / rate_hz)
// Channels are (Fx, Fy, Fz, Mx, My, Mz) in the wrench convention of wrench.hpp.
#pragma once

#include <cstdint>

#include "quadhil/rng.hpp"
#include "quadhil/wrench.hpp"

namespace quadhil {

struct SensorParams {
  double rate_hz = 1000.0;    // sample rate [Hz]
  double lowpass_hz = 100.0;  // first-order cut-off [Hz]
  Wrench noise_std;           // standard deviation per channel, before the filter [N, N m]
  Wrench bias;                // [N, N m]
  std::uint64_t seed = 0;

  // Throws std::invalid_argument unless rate_hz is finite and > 0, lowpass_hz > 0 (may be
  // +inf), noise_std finite and >= 0, bias finite.
  void validate() const;
};

class LoadCellSensor {
 public:
  explicit LoadCellSensor(const SensorParams& params = SensorParams{});

  void reset(const Wrench& truth);   // reseeds; the output starts at truth + bias
  void sample(const Wrench& truth);  // one sample of the acquisition chain

  const Wrench& measured() const { return y_; }
  double period() const { return 1.0 / params_.rate_hz; }

 private:
  Vec3 noise(const Vec3& std_dev);

  SensorParams params_;
  double alpha_;
  Rng rng_;
  Wrench y_;
};

}  // namespace quadhil
