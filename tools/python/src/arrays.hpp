#pragma once
// Private: numpy arrays in and out of the engine's types. Every check raises ValueError (pybind11
// translates std::invalid_argument) naming the argument, its shape or the first bad row; the data are
// copied once in C++ (row-major (N, 4) to structure-of-arrays), never touched per element in Python.
#include "bmm/kernels/quaternion.hpp"
#include "bmm/kernels/soa.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace bmm::python {

namespace py = pybind11;

/// Any array-like (a numpy array, a list, a tuple) as a numpy array; std::invalid_argument if numpy
/// cannot make one of it.
py::array as_array(const py::object& a, const std::string& name);

/// "(3, 4)" for messages.
std::string shape_of(const py::array& a);

/// Throws std::invalid_argument unless `a` has a real numeric dtype (bool, integer, floating).
void check_real(const py::array& a, const std::string& name);

/// `a` as a C-contiguous float64 array (a copy only if it is not one already).
py::array_t<double, py::array::c_style> as_doubles(const py::array& a, const std::string& name);

/// A float32 array stays float32 (for the float kernels); everything else real becomes float64.
bool is_float32(const py::array& a);

/// Rows of a (..., k) array: for shape (k,) one row (single = true), for (N, k) N rows.
struct Rows {
  std::size_t count = 0;
  bool single = false;
};
Rows rows_of(const py::array& a, py::ssize_t k, const std::string& name);

/// Every value finite, else std::invalid_argument naming the first bad row.
template <class T>
void check_finite(const T* data, std::size_t rows, std::size_t k, const std::string& name) {
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < k; ++j)
      if (!std::isfinite(static_cast<double>(data[i * k + j])))
        throw std::invalid_argument(name + ": row " + std::to_string(i) + " is not finite (NaN or infinity)");
}

/// An (N, 4) or (4,) array of unit quaternions (within kUnitNormTolerance) as structure-of-arrays.
template <class T>
QuaternionArray<T> quaternions(const py::array_t<T, py::array::c_style>& q, std::size_t rows, const std::string& name) {
  const T* data = q.data();
  check_finite(data, rows, 4, name);
  QuaternionArray<T> out(rows);
  const MutableQuaternionSpan<T> v = out.mutable_view();
  for (std::size_t i = 0; i < rows; ++i) {
    const T* r = data + 4 * i;
    const double norm = std::sqrt(double(r[0]) * r[0] + double(r[1]) * r[1] + double(r[2]) * r[2] + double(r[3]) * r[3]);
    if (!(std::abs(norm - 1) <= kUnitNormTolerance))
      throw std::invalid_argument(name + ": row " + std::to_string(i) + " has norm " + std::to_string(norm) +
                                  "; expected unit quaternions (w, x, y, z) within " + std::to_string(kUnitNormTolerance));
    v.w[i] = r[0];
    v.x[i] = r[1];
    v.y[i] = r[2];
    v.z[i] = r[3];
  }
  return out;
}

/// Structure-of-arrays quaternions as a new (N, 4) float64 array.
py::array_t<double> to_rows(QuaternionSpan<double> q);

/// Small fixed-size values.
Eigen::Vector3d vector3(const py::object& a, const std::string& name);
Eigen::Matrix4d matrix4(const py::object& a, const std::string& name);
py::array_t<double> to_array(const Eigen::VectorXd& v);
py::array_t<double> to_array(const Eigen::Matrix4d& m);

/// log density of a Bingham or a mixture (anything with log_density(QuaternionSpan<T>, span<T>)) at
/// the rows of Q: (N, 4) gives shape (N,) in Q's float type (float32 stays float32, the rest
/// float64), (4,) a float. The GIL is released while the kernel runs.
template <class T, class Density>
py::array_t<T> log_density_rows(const Density& d, const py::array& q, std::size_t rows) {
  const auto c = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(q);
  const QuaternionArray<T> x = quaternions<T>(c, rows, "Q");
  py::array_t<T> out(static_cast<py::ssize_t>(rows));
  {
    py::gil_scoped_release release;
    d.log_density(x.view(), std::span<T>(out.mutable_data(), rows));
  }
  return out;
}

template <class Density>
py::object log_density_of(const Density& d, const py::object& q_in) {
  const py::array q = as_array(q_in, "Q");
  check_real(q, "Q");
  const Rows r = rows_of(q, 4, "Q");
  py::array out = is_float32(q) ? py::array(log_density_rows<float>(d, q, r.count))
                                : py::array(log_density_rows<double>(d, q, r.count));
  if (r.single) return out[py::int_(0)];
  return out;
}

}  // namespace bmm::python
