// numpy <-> the dynamics' fixed-size values (Vec3, Quat, Wrench, four rotor speeds) for the
// Python module: float64 arrays out; arrays of any numeric dtype, lists or tuples of the right
// length in. Included by the module's binding files.
#pragma once
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <array>
#include <cstring>
#include <initializer_list>
#include <stdexcept>
#include <string>

#include "quadhil/rigid_body.hpp"

namespace nb = nanobind;

namespace quadhil::numpy_cast {

using Array = nb::ndarray<nb::numpy, double>;

// A new C-contiguous float64 array of the given shape, owning a copy of `data`.
inline nb::object new_array(const double* data, std::initializer_list<size_t> shape) {
  size_t n = 1;
  for (size_t s : shape) n *= s;
  double* buf = new double[n];
  std::memcpy(buf, data, n * sizeof(double));
  nb::capsule owner(buf, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  return Array(buf, shape.size(), shape.begin(), owner).cast();
}

// Reads exactly n doubles from a 1-D array (any dtype numpy can convert) or a list/tuple.
inline bool load_doubles(nb::handle src, uint32_t flags, nb::detail::cleanup_list* cleanup,
                         double* out, size_t n) noexcept {
  if (src.is_none()) return false;
  nb::detail::make_caster<nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>> arr;
  if (arr.from_python(src, flags & ~uint32_t(nb::detail::cast_flags::accepts_none), cleanup)) {
    const auto v = arr.value.view();
    if (v.shape(0) != n) return false;
    for (size_t i = 0; i < n; ++i) out[i] = v(i);
    return true;
  }
  if (!(flags & uint32_t(nb::detail::cast_flags::convert))) return false;
  PyObject* seq = src.ptr();
  if (!PyList_Check(seq) && !PyTuple_Check(seq)) return false;
  if (static_cast<size_t>(PySequence_Fast_GET_SIZE(seq)) != n) return false;
  for (size_t i = 0; i < n; ++i) {
    out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
    if (out[i] == -1.0 && PyErr_Occurred()) {
      PyErr_Clear();
      return false;
    }
  }
  return true;
}

template <typename T>
struct Flat;
template <>
struct Flat<Vec3> {
  static constexpr size_t n = 3;
  static void put(const Vec3& v, double* d) {
    d[0] = v.x;
    d[1] = v.y;
    d[2] = v.z;
  }
  static Vec3 get(const double* d) { return {d[0], d[1], d[2]}; }
};
template <>
struct Flat<Quat> {
  static constexpr size_t n = 4;
  static void put(const Quat& q, double* d) {
    d[0] = q.w;
    d[1] = q.x;
    d[2] = q.y;
    d[3] = q.z;
  }
  static Quat get(const double* d) { return {d[0], d[1], d[2], d[3]}; }
};
template <>
struct Flat<Wrench> {
  static constexpr size_t n = 6;
  static void put(const Wrench& w, double* d) {
    Flat<Vec3>::put(w.force, d);
    Flat<Vec3>::put(w.moment, d + 3);
  }
  static Wrench get(const double* d) { return {Flat<Vec3>::get(d), Flat<Vec3>::get(d + 3)}; }
};
template <>
struct Flat<std::array<double, 4>> {
  static constexpr size_t n = 4;
  static void put(const std::array<double, 4>& a, double* d) { std::memcpy(d, a.data(), sizeof a); }
  static std::array<double, 4> get(const double* d) { return {d[0], d[1], d[2], d[3]}; }
};

// A float64 C-contiguous copy/view of x with trailing dimension `width` and ndim 1 or 2.
inline nb::ndarray<const double, nb::c_contig, nb::device::cpu> rows_of(nb::handle x, size_t width,
                                                                        const char* what) {
  nb::object arr =
      nb::module_::import_("numpy").attr("ascontiguousarray")(x, nb::arg("dtype") = "float64");
  auto a = nb::cast<nb::ndarray<const double, nb::c_contig, nb::device::cpu>>(arr);
  const bool ok = (a.ndim() == 1 || a.ndim() == 2) && a.shape(a.ndim() - 1) == width;
  if (!ok)
    throw std::invalid_argument(std::string(what) + " must have shape (" + std::to_string(width) +
                                ",) or (N, " + std::to_string(width) + ")");
  return a;
}

}  // namespace quadhil::numpy_cast

namespace nanobind::detail {

using quadhil::numpy_cast::Flat;

template <typename T>
struct flat_caster {
  NB_TYPE_CASTER(T, io_name("numpy.typing.ArrayLike", "numpy.typing.NDArray[numpy.float64]"))

  bool from_python(handle src, uint32_t flags, cleanup_list* cleanup) noexcept {
    double d[Flat<T>::n];
    if (!quadhil::numpy_cast::load_doubles(src, flags, cleanup, d, Flat<T>::n)) return false;
    value = Flat<T>::get(d);
    return true;
  }
  static handle from_cpp(const T& v, rv_policy, cleanup_list*) noexcept {
    double d[Flat<T>::n];
    Flat<T>::put(v, d);
    try {
      return quadhil::numpy_cast::new_array(d, {Flat<T>::n}).release();
    } catch (python_error& e) {
      e.restore();
      return handle();
    }
  }
};

template <>
struct type_caster<quadhil::Vec3> : flat_caster<quadhil::Vec3> {};
template <>
struct type_caster<quadhil::Quat> : flat_caster<quadhil::Quat> {};
template <>
struct type_caster<quadhil::Wrench> : flat_caster<quadhil::Wrench> {};
template <>
struct type_caster<std::array<double, 4>> : flat_caster<std::array<double, 4>> {};

}  // namespace nanobind::detail
