#pragma once
// Private: numpy arrays in and out of the engine's types. Every check raises ValueError (pybind11
// translates std::invalid_argument) naming the argument, its shape or the first bad row; the data are
// copied once in C++ (row-major (N, 4) to structure-of-arrays), never touched per element in Python.
#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/kernels/quaternion_batch.hpp"
#include "bmm/kernels/soa.hpp"
#include "bmm/models/bingham.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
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

/// An (N, 4) or (4,) array of unit quaternions (within kUnitNormTolerance) as structure-of-arrays,
/// into `out` (resized to `rows`; its storage reused).
template <class T>
void quaternions_into(const py::array_t<T, py::array::c_style>& q, std::size_t rows, const std::string& name,
                      QuaternionArray<T>& out) {
  const T* data = q.data();
  out.resize(rows);
  if (bmm::from_rows(data, out.mutable_view())) return;  // one vectorized pass; else the exact check below
  check_finite(data, rows, 4, name);
  for (std::size_t i = 0; i < rows; ++i) {
    const T* r = data + 4 * i;
    const double norm = std::sqrt(double(r[0]) * r[0] + double(r[1]) * r[1] + double(r[2]) * r[2] + double(r[3]) * r[3]);
    if (!(std::abs(norm - 1) <= kUnitNormTolerance))
      throw std::invalid_argument(name + ": row " + std::to_string(i) + " has norm " + std::to_string(norm) +
                                  "; expected unit quaternions (w, x, y, z) within " + std::to_string(kUnitNormTolerance));
  }
}

/// The same into a new array.
template <class T>
QuaternionArray<T> quaternions(const py::array_t<T, py::array::c_style>& q, std::size_t rows, const std::string& name) {
  QuaternionArray<T> out;
  quaternions_into(q, rows, name, out);
  return out;
}

/// The calling thread's structure-of-arrays buffer number `Slot`, kept between calls: a large
/// call's conversion then reuses its pages instead of allocating, zero-filling and faulting in new
/// ones each time (what dominated 100k-row calls). It holds the largest size the thread has used
/// until the thread ends. A call uses it only while it runs (the kernels do not call back into
/// Python, so no call on the same thread can reuse it meanwhile).
template <class T, int Slot>
QuaternionArray<T>& thread_buffer() {
  thread_local QuaternionArray<T> buffer;
  return buffer;
}

/// Rows per parallel block of the conversions of many rows.
inline constexpr std::size_t kParallelRows = 16384;

/// A new (rows, 4) float64 array for `out_in` None, else `out_in` checked as a writable C-contiguous
/// (rows, 4) float64 array (std::invalid_argument naming what differs).
py::array_t<double> rows_output(std::size_t rows, const py::object& out_in);

/// Structure-of-arrays quaternions as a new (N, 4) float64 array (TBB-parallel for many rows, the
/// GIL released).
/// With `out` (not None): that writable C-contiguous (N, 4) float64 array, filled and returned (no
/// allocation, for repeated calls); std::invalid_argument naming what differs.
py::array_t<double> to_rows(QuaternionSpan<double> q, const py::object& out = py::none());

/// Small fixed-size values.
Eigen::Vector3d vector3(const py::object& a, const std::string& name);
Eigen::Matrix4d matrix4(const py::object& a, const std::string& name);
py::array_t<double> to_array(const Eigen::VectorXd& v);
py::array_t<double> to_array(const Eigen::Matrix4d& m);

/// `out` checked as a writable C-contiguous array of `rows` elements of type T (std::invalid_argument
/// naming what differs).
template <class T>
py::array_t<T> output_array(const py::object& out, std::size_t rows) {
  if (!py::isinstance<py::array>(out)) throw std::invalid_argument("out: expected a numpy array or None");
  const py::array a = py::reinterpret_borrow<py::array>(out);
  const char* type = sizeof(T) == 4 ? "float32" : "float64";
  if (!a.dtype().is(py::dtype::of<T>()))
    throw std::invalid_argument("out: dtype " + std::string(py::str(a.dtype())) + "; expected " + type + " (Q's float type)");
  if (a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != rows)
    throw std::invalid_argument("out: shape " + shape_of(a) + "; expected (" + std::to_string(rows) + ",)");
  if (!(a.flags() & py::array::c_style) || !a.writeable())
    throw std::invalid_argument("out: expected a writable contiguous array");
  return py::reinterpret_borrow<py::array_t<T>>(out);
}

/// Rows per block of log_density_rows: a multiple of every SIMD width, so that a block's results
/// are the bits of one call over all rows (the kernels are element-wise); the block's
/// structure-of-arrays copy (32 KB in float64) stays in the core's L1 cache.
inline constexpr std::size_t kLogDensityBlock = 1024;

/// Fewest rows per TBB task of a Bingham's log-densities (read straight from the rows).
inline constexpr std::size_t kRowsGrain = 4096;

/// log density of a Bingham or a mixture (anything with log_density(QuaternionSpan<T>, span<T>)) at
/// the rows of Q: (N, 4) gives shape (N,) in Q's float type (float32 stays float32, the rest
/// float64), (4,) a float. Blocks of rows are checked and evaluated in one pass, TBB-parallel, the
/// GIL released: a Bingham's straight from the rows (bingham_log_density_rows), a mixture's through
/// a structure-of-arrays copy of the block; a row that is not a unit quaternion is named as by quaternions().
/// `out`: None (a new array) or a writable C-contiguous array of shape (N,) in Q's float type, filled
/// and returned (no allocation: for repeated calls in a loop).
template <class T, class Density>
py::array_t<T> log_density_rows(const Density& d, const py::array& q, std::size_t rows, const py::object& out_in) {
  const auto c = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(q);
  py::array_t<T> out = out_in.is_none() ? py::array_t<T>(static_cast<py::ssize_t>(rows)) : output_array<T>(out_in, rows);
  const T* data = c.data();
  T* o = out.mutable_data();
  std::atomic<bool> outside{false};
  QuadraticFormCoefficients<T> coefficients;
  if constexpr (std::is_same_v<Density, Bingham>)
    coefficients = QuadraticFormCoefficients<T>::from_parameter_matrix(d.parameter_matrix(), d.log_normalizer());
  if constexpr (std::is_same_v<Density, Bingham>) {  // the rows read in registers, no copy
    py::gil_scoped_release release;
    // Element-wise with the same instructions in every lane and tail: any split gives the same bits.
    oneapi::tbb::parallel_for(oneapi::tbb::blocked_range<std::size_t>(0, rows, kRowsGrain),
                              [&](const oneapi::tbb::blocked_range<std::size_t>& r) {
                                const std::size_t start = r.begin();
                                if (!bmm::bingham_log_density_rows(coefficients, data + 4 * start,
                                                                   std::span<T>(o + start, r.size())))
                                  outside.store(true, std::memory_order_relaxed);
                              });
  } else {
    py::gil_scoped_release release;
    const std::size_t blocks = (rows + kLogDensityBlock - 1) / kLogDensityBlock;
    oneapi::tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
      const std::size_t start = b * kLogDensityBlock, n = std::min(kLogDensityBlock, rows - start);
      QuaternionArray<T>& x = thread_buffer<T, 0>();
      x.resize(kLogDensityBlock);
      const MutableQuaternionSpan<T> v = x.mutable_view();
      if (!bmm::from_rows(data + 4 * start, v.subspan(0, n))) {
        outside.store(true, std::memory_order_relaxed);
        return;
      }
      d.log_density(x.view().subspan(0, n), std::span<T>(o + start, n));
    });
  }
  if (outside.load()) {  // the exact check names the first bad row, or passes the rows near the band
    QuaternionArray<T>& x = thread_buffer<T, 0>();
    quaternions_into<T>(c, rows, "Q", x);
    py::gil_scoped_release release;
    d.log_density(x.view(), std::span<T>(o, rows));
  }
  return out;
}

template <class Density>
py::object log_density_of(const Density& d, const py::object& q_in, const py::object& out_in) {
  const py::array q = as_array(q_in, "Q");
  check_real(q, "Q");
  const Rows r = rows_of(q, 4, "Q");
  if (r.single && !out_in.is_none()) throw std::invalid_argument("out: given for a single quaternion; expected Q of shape (N, 4)");
  py::array out = is_float32(q) ? py::array(log_density_rows<float>(d, q, r.count, out_in))
                                : py::array(log_density_rows<double>(d, q, r.count, out_in));
  if (r.single) return out[py::int_(0)];
  return out;
}

}  // namespace bmm::python
