// bmm.log_normalizer, bmm.log_normalizer_derivatives: over N rows of concentrations in one
// TBB-parallel C++ loop, the GIL released.
#include "arrays.hpp"
#include "bindings.hpp"

#include "bmm/kernels/normalizer.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <string>

namespace bmm::python {
namespace {

// Every row within [kMinConcentration, 0], else std::invalid_argument naming the first bad row.
void check_concentrations(const double* k, std::size_t rows, const std::string& name) {
  check_finite(k, rows, 3, name);
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < 3; ++j)
      if (!(k[3 * i + j] <= 0 && k[3 * i + j] >= kMinConcentration))
        throw std::invalid_argument(name + ": row " + std::to_string(i) + " has k" + std::to_string(j + 1) + " = " +
                                    std::to_string(k[3 * i + j]) + "; expected concentrations in [" +
                                    std::to_string(kMinConcentration) + ", 0]");
}

py::object log_normalizer_py(const py::object& kappa) {
  const auto k = as_doubles(as_array(kappa, "K"), "K");
  const Rows r = rows_of(k, 3, "K");
  check_concentrations(k.data(), r.count, "K");
  py::array_t<double> out(static_cast<py::ssize_t>(r.count));
  const double* in = k.data();
  double* o = out.mutable_data();
  {
    py::gil_scoped_release release;
    oneapi::tbb::parallel_for(std::size_t{0}, r.count, [&](std::size_t i) {
      o[i] = log_normalizer(Eigen::Vector3d(in[3 * i], in[3 * i + 1], in[3 * i + 2]));
    });
  }
  if (r.single) return py::float_(o[0]);
  return out;
}

py::tuple log_normalizer_derivatives_py(const py::object& kappa) {
  const auto k = as_doubles(as_array(kappa, "K"), "K");
  const Rows r = rows_of(k, 3, "K");
  check_concentrations(k.data(), r.count, "K");
  py::array_t<double> log_f(static_cast<py::ssize_t>(r.count));
  py::array_t<double> grad({static_cast<py::ssize_t>(r.count), py::ssize_t{3}});
  const double* in = k.data();
  double* f = log_f.mutable_data();
  double* g = grad.mutable_data();
  {
    py::gil_scoped_release release;
    oneapi::tbb::parallel_for(std::size_t{0}, r.count, [&](std::size_t i) {
      const NormalizerDerivatives d = log_normalizer_derivatives(Eigen::Vector3d(in[3 * i], in[3 * i + 1], in[3 * i + 2]));
      f[i] = d.log_F;
      for (int j = 0; j < 3; ++j) g[3 * i + static_cast<std::size_t>(j)] = d.dlog_F[j];
    });
  }
  if (r.single) return py::make_tuple(f[0], grad.reshape({3}));
  return py::make_tuple(std::move(log_f), std::move(grad));
}

}  // namespace

void bind_normalizer(py::module_& m) {
  m.attr("MIN_CONCENTRATION") = kMinConcentration;
  m.def("log_normalizer", &log_normalizer_py, py::arg("K"),
        "log F(K) of the Bingham normalizer on S^3 (F(0) = 2 pi^2), for K of shape (3,) (a float) or (N, 3)\n"
        "(shape (N,)); every k in [MIN_CONCENTRATION, 0], any order.");
  m.def("log_normalizer_derivatives", &log_normalizer_derivatives_py, py::arg("K"),
        "(log F, dlogF/dK): dlogF of shape (3,) for K (3,), (N, 3) for K (N, 3); dlogF/dk_i = E[(v_i . x)^2].");
}

}  // namespace bmm::python
