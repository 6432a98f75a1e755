// bmm.Bingham and the single-Bingham operations: fit_bingham, multiply, kl_divergence.
#include "arrays.hpp"
#include "bindings.hpp"

#include "bmm/models/bingham.hpp"
#include "bmm/models/fit.hpp"
#include "bmm/models/sampling.hpp"

#include <oneapi/tbb/parallel_for.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <string>
#include <vector>

namespace bmm::python {
namespace {

SamplingMethod method_of(const std::string& method) {
  if (method == "exact") return SamplingMethod::exact;
  if (method == "mh") return SamplingMethod::metropolis_hastings;
  throw std::invalid_argument("method: '" + method + "' is not one of exact, mh");
}

py::array_t<double> sample_py(const Bingham& b, std::size_t n, std::uint64_t seed, const std::string& method,
                              const py::object& out_rows) {
  SamplingOptions o;
  o.method = method_of(method);
  py::array_t<double> out = rows_output(n, out_rows);
  double* rows = out.mutable_data();
  {
    py::gil_scoped_release release;
    // Block by block, each written as rows while it is in cache: block k of one call over all n
    // samples is the call over that block alone with first_stream = k (sampling.hpp), so the
    // result has the bits of sample(b, seed, all n) on any thread count.
    const std::size_t blocks = n == 0 ? 0 : (n - 1) / o.block_size + 1;
    oneapi::tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t k) {
      const std::size_t begin = k * o.block_size, count = std::min(o.block_size, n - begin);
      QuaternionArray<double>& x = thread_buffer<double, 1>();
      if (x.size() < count) x.resize(count);
      const MutableQuaternionSpan<double> block = x.mutable_view().subspan(0, count);
      SamplingOptions ok = o;
      ok.first_stream = o.first_stream + k;
      sample(b, seed, block, ok);
      bmm::to_rows(QuaternionSpan<double>(block), rows + 4 * begin);
    });
  }
  return out;
}

Bingham make_bingham(const py::object& kappa, const py::object& V) {
  return Bingham(vector3(kappa, "kappa"), matrix4(V, "V"));
}

Bingham fit_py(const py::object& q, const py::object& weights) {
  const auto c = as_doubles(as_array(q, "Q"), "Q");
  const Rows r = rows_of(c, 4, "Q");
  QuaternionArray<double>& x = thread_buffer<double, 0>();
  quaternions_into<double>(c, r.count, "Q", x);
  std::vector<double> w;
  if (!weights.is_none()) {
    const auto wa = as_doubles(as_array(weights, "weights"), "weights");
    if (!(wa.ndim() == 1 && static_cast<std::size_t>(wa.shape(0)) == r.count))
      throw std::invalid_argument("weights: shape " + shape_of(wa) + "; expected (" + std::to_string(r.count) +
                                  ",), one per row of Q");
    w.assign(wa.data(), wa.data() + r.count);
  }
  py::gil_scoped_release release;
  return fit_bingham(x.view(), w);
}

std::string repr(const Bingham& b) {
  std::string s = "Bingham(kappa=[";
  for (int i = 0; i < 3; ++i) s += (i ? ", " : "") + std::to_string(b.kappa()[i]);
  s += "], mode=[";
  for (int i = 0; i < 4; ++i) s += (i ? ", " : "") + std::to_string(b.mode()[i]);
  return s + "])";
}

}  // namespace

void bind_bingham(py::module_& m) {
  py::class_<Bingham>(m, "Bingham",
                      "The Bingham distribution on S^3 (paper eq. 4): B(x) = exp(sum_i k_i (v_i . x)^2) / F(K).\n\n"
                      "Bingham(kappa, V): kappa three values <= 0, V a (4, 4) orthonormal array whose columns are\n"
                      "v1..v4 as (w, x, y, z), v4 the mode. K is sorted ascending with V's columns. Bingham() is the\n"
                      "uniform distribution.")
      .def(py::init<>())
      .def(py::init(&make_bingham), py::arg("kappa"), py::arg("V"))
      .def_property_readonly("kappa", [](const Bingham& b) { return to_array(Eigen::VectorXd(b.kappa())); })
      .def_property_readonly("V", [](const Bingham& b) { return to_array(b.basis()); })
      .def_property_readonly("mode", [](const Bingham& b) { return to_array(Eigen::VectorXd(b.mode())); })
      .def_property_readonly("log_normalizer", &Bingham::log_normalizer, "log F(K)")
      .def("moments", [](const Bingham& b) { return to_array(Eigen::VectorXd(b.moments())); },
           "m_i = E[(v_i . x)^2] for i = 1..4 (they sum to 1)")
      .def("scatter", [](const Bingham& b) { return to_array(b.scatter()); }, "E[x x^T], (4, 4)")
      .def("parameter_matrix", [](const Bingham& b) { return to_array(b.parameter_matrix()); },
           "A = V diag(k1, k2, k3, 0) V^T")
      .def("log_density", &log_density_of<Bingham>, py::arg("Q"), py::arg("out") = py::none(),
           "log B(q) for unit quaternions Q of shape (N, 4) (shape (N,), in Q's float type: float32 or float64)\n"
           "or (4,) (a float); out: an array of shape (N,) in that type to fill instead of a new one")
      .def("entropy", &Bingham::entropy, "differential entropy w.r.t. the surface measure of S^3, nats")
      .def("sample", &sample_py, py::arg("n"), py::arg("seed") = 0, py::arg("method") = "exact", py::arg("out") = py::none(),
           "n samples as an (n, 4) array: method exact (rejection, i.i.d.) or mh (Metropolis-Hastings);\n"
           "the same for a seed on any thread count; out: an (n, 4) float64 array to fill instead of a new one")
      .def("__repr__", &repr);
  m.def("fit_bingham", &fit_py, py::arg("Q"), py::arg("weights") = py::none(),
        "The maximum-likelihood Bingham of unit quaternions Q (N, 4), optionally weighted (weights >= 0)");
  m.def(
      "multiply",
      [](const Bingham& a, const Bingham& b) {
        const BinghamProduct p = multiply(a, b);
        return py::make_tuple(p.product, p.log_integral);
      },
      py::arg("a"), py::arg("b"), "(the normalized product of two Bingham densities, log of the integral of a b)");
  m.def("kl_divergence", &kl_divergence, py::arg("a"), py::arg("b"), "KL(a || b) in nats (closed form)");
}

}  // namespace bmm::python
