// Conversions between numpy and the library's types, shared by the module's sources.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/math/motor.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::python {

namespace py = pybind11;

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

// A (rows, cols) float32 view of `a` (converted where it is another dtype or layout), with its
// shape and finiteness checked; `name` names the argument in the error.
inline FloatArray matrix(const py::handle& a, py::ssize_t cols, const char* name, bool allow_empty = true) {
  FloatArray m;
  try {
    m = FloatArray::ensure(a);
  } catch (const py::error_already_set&) {
    m = FloatArray();
  }
  if (!m) throw Error(std::string(name) + ": expected an array of numbers");
  if (m.ndim() == 1 && m.shape(0) == cols) m = m.reshape({py::ssize_t(1), cols});
  if (m.ndim() != 2 || m.shape(1) != cols)
    throw Error(std::string(name) + ": expected shape (N, " + std::to_string(cols) + "), got " + std::to_string(m.ndim()) +
                " dimensions" + (m.ndim() >= 2 ? " (…, " + std::to_string(m.shape(m.ndim() - 1)) + ")" : ""));
  if (!allow_empty && m.shape(0) == 0) throw Error(std::string(name) + ": is empty");
  const float* p = m.data();
  for (py::ssize_t i = 0, n = m.size(); i < n; ++i)
    if (!std::isfinite(p[i]))
      throw Error(std::string(name) + "[" + std::to_string(i / cols) + "][" + std::to_string(i % cols) + "] is not finite");
  return m;
}

inline world::SphereWorld world_from_array(const py::handle& a) {
  const FloatArray m = matrix(a, 4, "spheres");
  const py::ssize_t n = m.shape(0);
  std::vector<float> x(n), y(n), z(n), r(n);
  const auto v = m.unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    x[i] = v(i, 0);
    y[i] = v(i, 1);
    z[i] = v(i, 2);
    r[i] = v(i, 3);
    if (!(r[i] > 0.0f)) throw Error("spheres[" + std::to_string(i) + "][3]: the radius must be > 0");
  }
  return world::SphereWorld(std::move(x), std::move(y), std::move(z), std::move(r));
}

// A SphereWorld, or anything world_from_array takes.
inline std::shared_ptr<world::SphereWorld> as_world(const py::handle& w) {
  if (py::isinstance<world::SphereWorld>(w)) return w.cast<std::shared_ptr<world::SphereWorld>>();
  return std::make_shared<world::SphereWorld>(world_from_array(w));
}

// A read-only numpy view of v, kept alive by `owner` (no copy).
inline py::array view(const std::vector<float>& v, const py::object& owner) {
  py::array a(py::dtype::of<float>(), {static_cast<py::ssize_t>(v.size())}, {static_cast<py::ssize_t>(sizeof(float))}, v.data(),
              owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// A pose from a sequence of 3 (x, y, z) or 7 (x, y, z, qw, qx, qy, qz) numbers (the quaternion
// normalised, zero refused).
inline Motorf pose_of(const py::handle& a, const std::string& name) {
  FloatArray m;
  try {
    m = FloatArray::ensure(a);
  } catch (const py::error_already_set&) {
    m = FloatArray();
  }
  if (!m || m.ndim() != 1 || (m.shape(0) != 3 && m.shape(0) != 7))
    throw Error(name + ": expected (x, y, z) or (x, y, z, qw, qx, qy, qz)");
  const float* p = m.data();
  for (py::ssize_t i = 0; i < m.shape(0); ++i)
    if (!std::isfinite(p[i])) throw Error(name + "[" + std::to_string(i) + "] is not finite");
  if (m.shape(0) == 3) return Motorf::from_translation({p[0], p[1], p[2]});
  const double n = std::sqrt(double(p[3]) * p[3] + double(p[4]) * p[4] + double(p[5]) * p[5] + double(p[6]) * p[6]);
  if (!(n > 1e-9)) throw Error(name + ": the quaternion (qw, qx, qy, qz) must not be zero");
  return Motorf(Rotor<float>(float(p[3] / n), float(p[4] / n), float(p[5] / n), float(p[6] / n)), Vec3<float>(p[0], p[1], p[2]));
}

// (x, y, z, qw, qx, qy, qz) of a pose.
inline py::array_t<float> pose_array(const Motorf& m) {
  py::array_t<float> a(7);
  auto v = a.mutable_unchecked<1>();
  v(0) = m.translation.x;
  v(1) = m.translation.y;
  v(2) = m.translation.z;
  v(3) = m.rotor.w;
  v(4) = m.rotor.x;
  v(5) = m.rotor.y;
  v(6) = m.rotor.z;
  return a;
}

// The module's parts.
void bind_perception(py::module_& m);
void bind_scenes(py::module_& m);

}  // namespace gmapp::python
