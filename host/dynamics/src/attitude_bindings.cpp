// quadhil._dynamics' attitude conversions: quaternion, aerospace yaw-pitch-roll, the paper's
// body 1-2-3 angles (Eq. 11) and the DCM, each (k,) -> (m,) or row by row (N, k) -> (N, m).
#include "attitude_bindings.hpp"

#include <nanobind/ndarray.h>

#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "quadhil/attitude.hpp"
#include "numpy_cast.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace quadhil;
using quadhil::numpy_cast::Array;
using quadhil::numpy_cast::Flat;
using quadhil::numpy_cast::rows_of;

namespace {

// Applies f row by row: (In,) -> out_shape, (N, In) -> (N, *out_shape).
template <size_t In, size_t Out, typename F>
nb::object map_rows(nb::handle x, const char* what, std::initializer_list<size_t> out_shape, F f) {
  const auto a = rows_of(x, In, what);
  const size_t n = a.ndim() == 1 ? 1 : a.shape(0);
  std::unique_ptr<double[]> out(new double[n * Out]);
  for (size_t r = 0; r < n; ++r) f(a.data() + r * In, out.get() + r * Out);
  std::array<size_t, 3> shape{n};
  size_t ndim = a.ndim() == 1 ? 0 : 1;
  for (size_t s : out_shape) shape[ndim++] = s;
  double* buf = out.release();
  nb::capsule owner(buf, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  return Array(buf, ndim, shape.data(), owner).cast();
}

Quat unit_quat(const double* d) {
  const Quat q{d[0], d[1], d[2], d[3]};
  const double n = norm(q);
  if (!(std::isfinite(n) && n > 0.0))
    throw std::invalid_argument("quaternions must be finite and non-zero");
  return normalized(q);
}

void put_angles(double a, double b, double c, double* d) {
  d[0] = a;
  d[1] = b;
  d[2] = c;
}

}  // namespace

void bind_attitude(nb::module_& m) {
  m.def(
      "quat_to_ypr",
      [](nb::handle q) {
        return map_rows<4, 3>(q, "quat", {3}, [](const double* d, double* o) {
          const Ypr a = ypr_from_quat(unit_quat(d));
          put_angles(a.yaw, a.pitch, a.roll, o);
        });
      },
      "quat"_a, "(w, x, y, z) B->N -> aerospace (yaw, pitch, roll) [rad], R = Rz Ry Rx.");
  m.def(
      "ypr_to_quat",
      [](nb::handle a) {
        return map_rows<3, 4>(a, "ypr", {4}, [](const double* d, double* o) {
          Flat<Quat>::put(quat_from_ypr({d[0], d[1], d[2]}), o);
        });
      },
      "ypr"_a, "(yaw, pitch, roll) [rad] -> unit quaternion (w, x, y, z) B->N.");
  m.def(
      "quat_to_body123",
      [](nb::handle q) {
        return map_rows<4, 3>(q, "quat", {3}, [](const double* d, double* o) {
          const Body123 a = body123_from_quat(unit_quat(d));
          put_angles(a.q1, a.q2, a.q3, o);
        });
      },
      "quat"_a,
      "(w, x, y, z) B->N -> the paper's body 1-2-3 angles (q_rx, q_ry, q_rz) [rad] of Eq. 11.");
  m.def(
      "body123_to_quat",
      [](nb::handle a) {
        return map_rows<3, 4>(a, "angles", {4}, [](const double* d, double* o) {
          Flat<Quat>::put(quat_from_body123({d[0], d[1], d[2]}), o);
        });
      },
      "angles"_a,
      "Body 1-2-3 angles (q_rx, q_ry, q_rz) [rad] -> unit quaternion (w, x, y, z) B->N.");
  m.def(
      "ypr_to_body123",
      [](nb::handle a) {
        return map_rows<3, 3>(a, "ypr", {3}, [](const double* d, double* o) {
          const Body123 b = body123_from_quat(quat_from_ypr({d[0], d[1], d[2]}));
          put_angles(b.q1, b.q2, b.q3, o);
        });
      },
      "ypr"_a, "Aerospace (yaw, pitch, roll) -> body 1-2-3 (q_rx, q_ry, q_rz) [rad].");
  m.def(
      "body123_to_ypr",
      [](nb::handle a) {
        return map_rows<3, 3>(a, "angles", {3}, [](const double* d, double* o) {
          const Ypr y = ypr_from_quat(quat_from_body123({d[0], d[1], d[2]}));
          put_angles(y.yaw, y.pitch, y.roll, o);
        });
      },
      "angles"_a, "Body 1-2-3 (q_rx, q_ry, q_rz) -> aerospace (yaw, pitch, roll) [rad].");
  m.def(
      "quat_to_dcm",
      [](nb::handle q) {
        return map_rows<4, 9>(q, "quat", {3, 3}, [](const double* d, double* o) {
          const Mat3 r = dcm_from_quat(unit_quat(d));
          std::memcpy(o, r.m, sizeof r.m);
        });
      },
      "quat"_a, "(w, x, y, z) -> N_R_B (v_N = R v_B), the transpose of the paper's Eq. 11 B_R_N.");
}
