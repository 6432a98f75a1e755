#include "arrays.hpp"

#include "bmm/kernels/quaternion_batch.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>

namespace bmm::python {

py::array as_array(const py::object& a, const std::string& name) {
  py::array out = py::array::ensure(a);
  if (!out) {
    PyErr_Clear();
    throw std::invalid_argument(name + ": not an array (expected an array-like of numbers)");
  }
  return out;
}

std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i > 0) s += ", ";
    s += std::to_string(a.shape(i));
  }
  if (a.ndim() == 1) s += ",";
  return s + ")";
}

void check_real(const py::array& a, const std::string& name) {
  const char kind = a.dtype().kind();
  if (kind != 'b' && kind != 'i' && kind != 'u' && kind != 'f')
    throw std::invalid_argument(name + ": dtype " + std::string(py::str(a.dtype())) +
                                " is not a real number type (expected float64 or float32)");
}

py::array_t<double, py::array::c_style> as_doubles(const py::array& a, const std::string& name) {
  check_real(a, name);
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
}

bool is_float32(const py::array& a) { return a.dtype().kind() == 'f' && a.dtype().itemsize() == 4; }

Rows rows_of(const py::array& a, py::ssize_t k, const std::string& name) {
  if (a.ndim() == 1 && a.shape(0) == k) return {1, true};
  if (a.ndim() == 2 && a.shape(1) == k) return {static_cast<std::size_t>(a.shape(0)), false};
  throw std::invalid_argument(name + ": shape " + shape_of(a) + "; expected (" + std::to_string(k) + ",) or (N, " +
                              std::to_string(k) + ")");
}

py::array_t<double> rows_output(std::size_t rows, const py::object& out_in) {
  if (out_in.is_none()) return py::array_t<double>({static_cast<py::ssize_t>(rows), py::ssize_t{4}});
  if (!py::isinstance<py::array>(out_in)) throw std::invalid_argument("out: expected a numpy array or None");
  const py::array a = py::reinterpret_borrow<py::array>(out_in);
  if (!a.dtype().is(py::dtype::of<double>()))
    throw std::invalid_argument("out: dtype " + std::string(py::str(a.dtype())) + "; expected float64");
  if (a.ndim() != 2 || static_cast<std::size_t>(a.shape(0)) != rows || a.shape(1) != 4)
    throw std::invalid_argument("out: shape " + shape_of(a) + "; expected (" + std::to_string(rows) + ", 4)");
  if (!(a.flags() & py::array::c_style) || !a.writeable())
    throw std::invalid_argument("out: expected a writable contiguous array");
  return py::reinterpret_borrow<py::array_t<double>>(out_in);
}

py::array_t<double> to_rows(QuaternionSpan<double> q, const py::object& out_in) {
  py::array_t<double> out = rows_output(q.size(), out_in);
  double* d = out.mutable_data();
  if (q.size() < kParallelRows) {
    bmm::to_rows(q, d);
    return out;
  }
  {
    py::gil_scoped_release release;
    const std::size_t blocks = (q.size() + kParallelRows - 1) / kParallelRows;
    oneapi::tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
      const std::size_t start = b * kParallelRows;
      bmm::to_rows(q.subspan(start, std::min(kParallelRows, q.size() - start)), d + 4 * start);
    });
  }
  return out;
}

Eigen::Vector3d vector3(const py::object& a, const std::string& name) {
  const auto d = as_doubles(as_array(a, name), name);
  if (!(d.ndim() == 1 && d.shape(0) == 3))
    throw std::invalid_argument(name + ": shape " + shape_of(d) + "; expected (3,)");
  check_finite(d.data(), 1, 3, name);
  return {d.data()[0], d.data()[1], d.data()[2]};
}

Eigen::Matrix4d matrix4(const py::object& a, const std::string& name) {
  const auto d = as_doubles(as_array(a, name), name);
  if (!(d.ndim() == 2 && d.shape(0) == 4 && d.shape(1) == 4))
    throw std::invalid_argument(name + ": shape " + shape_of(d) + "; expected (4, 4)");
  check_finite(d.data(), 4, 4, name);
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) m(i, j) = d.data()[4 * i + j];
  return m;
}

py::array_t<double> to_array(const Eigen::VectorXd& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) out.mutable_data()[i] = v[i];
  return out;
}

py::array_t<double> to_array(const Eigen::Matrix4d& m) {
  py::array_t<double> out({py::ssize_t{4}, py::ssize_t{4}});
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) out.mutable_data()[4 * i + j] = m(i, j);
  return out;
}

}  // namespace bmm::python
