// RK4 steps per second of the dynamics core on one core, and plant steps per second.
// Usage: bench_dynamics [steps]
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "quadhil/plant.hpp"
#include "quadhil/rigid_body.hpp"

namespace {

template <typename F>
double seconds(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 2000000;
  using namespace quadhil;

  RigidBody body;
  body.reset({{}, {}, {0.99, 0.05, 0.1, 0.02}, {0.3, -0.2, 0.5}});
  const Wrench w{{0.4, -0.3, -11.77}, {0.01, -0.02, 0.005}};  // near hover, tumbling slowly
  const double t_body = seconds([&] {
    for (long i = 0; i < n; ++i) body.step(w, 1e-3);
  });

  Plant plant;
  const long n_plant = n / 10;
  const std::array<double, 4> us{1320.0, 1320.0, 1320.0,
                                 1320.0};  // slow climb, as bench_dynamics.py
  const double t_plant = seconds([&] {
    for (long i = 0; i < n_plant; ++i) plant.step(us, 0.008);
  });

  // Printing the states keeps the loops from being optimized away.
  std::printf("rigid body RK4 (1 substep): %.0f steps/s (%.1f ns/step), z = %.3f\n", n / t_body,
              1e9 * t_body / n, body.state().pos.z);
  std::printf(
      "plant 8 ms step (1 kHz load cell, 8 samples): %.0f steps/s (%.2f us/step), z = %.3f\n",
      n_plant / t_plant, 1e6 * t_plant / n_plant, plant.body().state().pos.z);
  return 0;
}
