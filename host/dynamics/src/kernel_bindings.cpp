// quadhil._dynamics.LockstepKernel: the native lockstep loop (lockstep_kernel.hpp) and the
// run-log cell format it writes, for quadhil/loop/native.py.
#include "kernel_bindings.hpp"

#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "numpy_cast.hpp"
#include "quadhil/csv_cells.hpp"
#include "quadhil/lockstep_kernel.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace quadhil;

namespace {

std::string bytes_of(nb::bytes b) { return {b.c_str(), b.size()}; }

nb::bytes to_bytes(const std::string& s) { return nb::bytes(s.data(), s.size()); }

template <std::size_t N>
std::array<double, N> doubles(nb::handle seq, const char* what) {
  if (nb::len(seq) != N) throw std::invalid_argument(std::string(what) + ": wrong length");
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = nb::cast<double>(seq[i]);
  return out;
}

nb::object state_array(const StateVector& s) {
  return quadhil::numpy_cast::new_array(s.data(), {s.size()});
}

double number(nb::dict d, const char* key) {
  if (!d.contains(key)) throw std::invalid_argument(std::string("sensor model without ") + key);
  return nb::cast<double>(d[key]);
}

// ImuModel's parameters as native.py hands them over: mount (3x3, row by row), gravity_n,
// bias_gyro, bias_acc, noise_gyro, noise_acc, temp_c.
ImuModelParams imu_params(nb::dict d) {
  ImuModelParams p;
  const auto mount = doubles<9>(d["mount"], "mount");
  for (int i = 0; i < 9; ++i) p.mount.m[i / 3][i % 3] = mount[i];
  p.gravity_n = doubles<3>(d["gravity_n"], "gravity_n");
  p.bias_gyro = doubles<3>(d["bias_gyro"], "bias_gyro");
  p.bias_acc = doubles<3>(d["bias_acc"], "bias_acc");
  p.noise_gyro = number(d, "noise_gyro");
  p.noise_acc = number(d, "noise_acc");
  p.temp_c = number(d, "temp_c");
  return p;
}

// BaroModel's: p0_pa, t0_k, lapse_k_per_m, exponent, field_elevation_m, noise_pa, temp_c.
BaroModelParams baro_params(nb::dict d) {
  return {number(d, "p0_pa"),
          number(d, "t0_k"),
          number(d, "lapse_k_per_m"),
          number(d, "exponent"),
          number(d, "field_elevation_m"),
          number(d, "noise_pa"),
          number(d, "temp_c")};
}

std::vector<double> draws(nb::bytes b, const char* what) {
  if (b.size() % sizeof(double))
    throw std::invalid_argument(std::string(what) + ": not float64 values");
  std::vector<double> out(b.size() / sizeof(double));
  std::memcpy(out.data(), b.c_str(), b.size());
  return out;
}

using Field = std::pair<std::size_t, std::string>;                  // offset, struct code
using Column = std::pair<std::vector<int>, std::optional<double>>;  // fields, scale

void make_kernel(LockstepKernel* self, Plant& plant, std::uintptr_t handle, std::uintptr_t step_io,
                 std::uintptr_t uart_read, std::uint64_t cycles, double dt, long telemetry_every,
                 nb::bytes telemetry_request, std::size_t delay_steps, std::optional<double> cut_t,
                 double motor_min_us, std::uint8_t hil_id, std::vector<int> hil_wire_index,
                 nb::handle hil_inv_lsb, std::uint8_t telemetry_id, std::size_t telemetry_size,
                 std::vector<Field> telemetry_fields, std::vector<Column> telemetry_columns,
                 nb::handle state, std::uint8_t seq, bool resting,
                 std::optional<nb::bytes> telemetry, bool fresh, std::optional<nb::dict> imu,
                 std::optional<nb::dict> baro, std::uintptr_t mpu6050_set,
                 std::uintptr_t ms5611_set) {
  if (!handle || !step_io || !uart_read)
    throw std::invalid_argument("emulator entry points missing");
  if ((imu && !mpu6050_set) || (baro && !ms5611_set))
    throw std::invalid_argument("a sensor fed without its emulator entry point");
  if (telemetry_every < 1) throw std::invalid_argument("telemetry_every must be >= 1");
  KernelConfig c;
  c.emulator.handle = reinterpret_cast<qe_t*>(handle);
  c.emulator.step_io = reinterpret_cast<decltype(&qe_step_io)>(step_io);
  c.emulator.uart_read = reinterpret_cast<decltype(&qe_uart_read)>(uart_read);
  c.cycles = cycles;
  c.dt = dt;
  c.telemetry_every = telemetry_every;
  c.telemetry_request = bytes_of(telemetry_request);
  c.delay_steps = delay_steps;
  c.has_cut = cut_t.has_value();
  c.cut_t = cut_t.value_or(0.0);
  c.motor_min_us = motor_min_us;
  c.emulator.mpu6050_set = reinterpret_cast<decltype(&qe_mpu6050_set)>(mpu6050_set);
  c.emulator.ms5611_set = reinterpret_cast<decltype(&qe_ms5611_set)>(ms5611_set);
  c.has_imu = imu.has_value();
  if (imu) c.imu = imu_params(*imu);
  c.has_baro = baro.has_value();
  if (baro) c.baro = baro_params(*baro);
  c.hil.id = hil_id;
  if (hil_wire_index.size() != 12) throw std::invalid_argument("hil_wire_index: wrong length");
  for (std::size_t i = 0; i < 12; ++i) {
    if (hil_wire_index[i] < 0 || hil_wire_index[i] >= 12)
      throw std::invalid_argument("hil_wire_index out of range");
    c.hil.wire_index[i] = hil_wire_index[i];
  }
  c.hil.inv_lsb = doubles<12>(hil_inv_lsb, "hil_inv_lsb");
  c.telemetry.id = telemetry_id;
  c.telemetry.size = telemetry_size;
  const std::string codes = "BbHhIi";
  for (const auto& [offset, code] : telemetry_fields) {
    if (code.size() != 1 || codes.find(code[0]) == std::string::npos)
      throw std::invalid_argument("telemetry field type must be one of " + codes);
    const std::size_t width = (code[0] == 'B' || code[0] == 'b')   ? 1
                              : (code[0] == 'H' || code[0] == 'h') ? 2
                                                                   : 4;
    if (offset + width > telemetry_size)
      throw std::invalid_argument("telemetry field beyond the payload");
    c.telemetry.fields.push_back({offset, code[0]});
  }
  for (const auto& [fields, scale] : telemetry_columns) {
    for (int f : fields)
      if (f < 0 || static_cast<std::size_t>(f) >= c.telemetry.fields.size())
        throw std::invalid_argument("telemetry column names an unknown field");
    c.telemetry.columns.push_back({fields, scale.value_or(0.0), scale.has_value()});
  }
  if (telemetry && telemetry->size() != telemetry_size)
    throw std::invalid_argument("telemetry payload of the wrong size");
  auto* k = new (self) LockstepKernel(plant, std::move(c), doubles<12>(state, "state"), seq);
  k->resting = resting;
  if (telemetry) {
    k->telemetry = bytes_of(*telemetry);
    k->has_telemetry = true;
    k->fresh = fresh;
  }
}

}  // namespace

void bind_kernel(nb::module_& m) {
  nb::enum_<LockstepKernel::Stop>(m, "KernelStop")
      .value("done", LockstepKernel::Stop::kDone)
      .value("out_of_range", LockstepKernel::Stop::kOutOfRange)
      .value("emulator_error", LockstepKernel::Stop::kEmulatorError)
      .value("bad_telemetry", LockstepKernel::Stop::kBadTelemetry);

  nb::class_<LockstepKernel>(m, "LockstepKernel",
                             "The lockstep loop's per-step sequence in native code "
                             "(quadhil/loop/native.py builds and drives it).")
      .def("__init__", &make_kernel, "plant"_a, "handle"_a, "step_io"_a, "uart_read"_a, "cycles"_a,
           "dt"_a, "telemetry_every"_a, "telemetry_request"_a, "delay_steps"_a, "cut_t"_a,
           "motor_min_us"_a, "hil_id"_a, "hil_wire_index"_a, "hil_inv_lsb"_a, "telemetry_id"_a,
           "telemetry_size"_a, "telemetry_fields"_a, "telemetry_columns"_a, "state"_a, "seq"_a,
           "resting"_a, "telemetry"_a.none(), "fresh"_a, "imu"_a.none() = nb::none(),
           "baro"_a.none() = nb::none(), "mpu6050_set"_a = 0, "ms5611_set"_a = 0,
           nb::keep_alive<1, 2>())
      .def(
          "set_noise",
          [](LockstepKernel& k, nb::bytes imu, nb::bytes baro) {
            k.set_noise(draws(imu, "imu"), draws(baro, "baro"));
          },
          "imu"_a, "baro"_a,
          "The next run's standard normal draws (float64 bytes): per step the IMU model's, "
          "and the barometer's, in the order the Python models draw them.")
      .def(
          "run",
          [](LockstepKernel& k, long k0, long k1, nb::bytes first_bytes, const std::string& sp) {
            const std::string first = bytes_of(first_bytes);
            nb::gil_scoped_release unlocked;  // touches no Python object
            return k.run(k0, k1, first, sp);
          },
          "k0"_a, "k1"_a, "first_bytes"_a, "setpoint_cells"_a,
          "Steps k0..k1-1; returns why it stopped (KernelStop).")
      .def("take_rows", &LockstepKernel::take_rows,
           "CSV rows (\\r\\n-terminated) since the last call")
      .def(
          "take_unmatched",
          [](LockstepKernel& k) {
            std::vector<std::tuple<std::string, int, nb::bytes>> out;
            for (const auto& f : k.take_unmatched())
              out.emplace_back(
                  f.direction == 'b' ? std::string("bad") : std::string(1, f.direction), f.cmd,
                  to_bytes(f.payload));
            return out;
          },
          "frames other than telemetry since the last call, as the FrameParser reports them")
      .def_prop_ro("state", [](const LockstepKernel& k) { return state_array(k.state); })
      .def_prop_ro("sent", [](const LockstepKernel& k) { return state_array(k.sent); })
      .def_ro("resting", &LockstepKernel::resting)
      .def_ro("seq", &LockstepKernel::seq)
      .def_ro("steps", &LockstepKernel::steps)
      .def_ro("rows", &LockstepKernel::rows)
      .def_ro("last_t", &LockstepKernel::last_t)
      .def_ro("board_s", &LockstepKernel::board_s)
      .def_ro("vehicle_s", &LockstepKernel::vehicle_s)
      .def_ro("fresh", &LockstepKernel::fresh)
      .def_ro("emulator_status", &LockstepKernel::emulator_status)
      .def_prop_ro("telemetry",
                   [](const LockstepKernel& k) {
                     return k.has_telemetry ? nb::object(to_bytes(k.telemetry)) : nb::none();
                   })
      .def_prop_ro("bad_payload", [](const LockstepKernel& k) { return to_bytes(k.bad_payload); })
      .def_prop_rw(
          "parser_buffer", [](const LockstepKernel& k) { return to_bytes(k.reader.buffer); },
          [](LockstepKernel& k, nb::bytes b) { k.reader.buffer = bytes_of(b); })
      .def_prop_rw(
          "bad_checksums", [](const LockstepKernel& k) { return k.reader.bad_checksums; },
          [](LockstepKernel& k, std::uint64_t n) { k.reader.bad_checksums = n; });

  m.def(
      "format_cell",
      [](double v, int digits) {
        std::string s;
        append_g(s, v, digits);
        return s;
      },
      "v"_a, "digits"_a = 6, "A float as the native loop writes it to the run log (%.{digits}g).");
}
