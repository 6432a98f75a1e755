// bmm.BinghamMixture (weights, components, log_density, sample, map_estimate), the product of
// mixtures and bmm.MapEstimate.
#include "arrays.hpp"
#include "bindings.hpp"

#include "bmm/models/map_estimate.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_product.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <pybind11/stl.h>

#include <string>
#include <vector>

namespace bmm::python {
namespace {

BinghamMixture make_mixture(const py::object& weights, const std::vector<Bingham>& components) {
  const auto w = as_doubles(as_array(weights, "weights"), "weights");
  if (!(w.ndim() == 1 && static_cast<std::size_t>(w.shape(0)) == components.size()))
    throw std::invalid_argument("weights: shape " + shape_of(w) + "; expected (" + std::to_string(components.size()) +
                                ",), one per component");
  return BinghamMixture(std::vector<double>(w.data(), w.data() + components.size()), components);
}

py::object mixture_log_density(const BinghamMixture& m, const py::object& q, const py::object& out) {
  if (m.empty()) throw std::invalid_argument("log_density: the mixture is empty");
  return log_density_of(m, q, out);
}

}  // namespace

MapEstimate map_estimate(const BinghamMixture& m, std::size_t samples, std::uint64_t seed) {
  if (m.empty()) throw std::invalid_argument("map_estimate: the mixture is empty");
  MapOptions o;
  o.samples = samples;
  MapEstimator estimator(o);  // validates (samples >= 1)
  py::gil_scoped_release release;
  return estimator.estimate(m, seed);
}

void bind_mixture(py::module_& m) {
  py::class_<MapEstimate>(m, "MapEstimate", "The MAP of a mixture: sample, keep the best, refine (models/map_estimate.hpp)")
      .def_property_readonly("mode", [](const MapEstimate& e) { return to_array(Eigen::VectorXd(e.mode.wxyz())); },
                             "the MAP estimate (w, x, y, z), unit, w >= 0")
      .def_readonly("log_density", &MapEstimate::log_density)
      .def_property_readonly("best_sample",
                             [](const MapEstimate& e) { return to_array(Eigen::VectorXd(e.best_sample.wxyz())); })
      .def_readonly("best_sample_log_density", &MapEstimate::best_sample_log_density)
      .def_readonly("refine_iterations", &MapEstimate::refine_iterations)
      .def_readonly("converged", &MapEstimate::converged);

  py::class_<BinghamMixture>(m, "BinghamMixture",
                             "A Bingham mixture sum_i alpha_i B_i: BinghamMixture(weights, components), weights >= 0\n"
                             "summing to 1 (within 1e-9; renormalized), components a list of Bingham.")
      .def(py::init(&make_mixture), py::arg("weights"), py::arg("components"))
      .def(py::init<const Bingham&>(), py::arg("component"))
      .def_property_readonly("weights", [](const BinghamMixture& x) {
        return to_array(Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(x.weights().data(), static_cast<Eigen::Index>(x.size()))));
      })
      .def_property_readonly("components",
                             [](const BinghamMixture& x) { return std::vector<Bingham>(x.components().begin(), x.components().end()); })
      .def("__len__", &BinghamMixture::size)
      .def("log_density", &mixture_log_density, py::arg("Q"), py::arg("out") = py::none(),
           "log BMM(q) for unit quaternions Q (N, 4) (shape (N,), Q's float type) or (4,) (a float); out: an\n"
           "array of shape (N,) in that type to fill instead of a new one")
      .def(
          "sample",
          [](const BinghamMixture& x, std::size_t n, std::uint64_t seed, const py::object& out_rows) {
            if (x.empty()) throw std::invalid_argument("sample: the mixture is empty");
            QuaternionArray<double>& out = thread_buffer<double, 1>();
            out.resize(n);
            std::vector<std::size_t> counts(x.size());
            {
              py::gil_scoped_release release;
              sample(x, seed, out.mutable_view(), counts);
            }
            return to_rows(out.view(), out_rows);
          },
          py::arg("n"), py::arg("seed") = 0, py::arg("out") = py::none(),
          "n samples as an (n, 4) array (the same for a seed on any thread count); out: an (n, 4) float64\n"
          "array to fill instead of a new one")
      .def("map_estimate", &map_estimate, py::arg("samples") = 50000, py::arg("seed") = 0,
           "The MAP: `samples` draws, the most probable refined (the paper's 50,000)")
      .def("__repr__", [](const BinghamMixture& x) -> std::string {
        return "BinghamMixture(" + std::to_string(x.size()) + " components)";
      });

  m.def(
      "multiply", [](const BinghamMixture& a, const BinghamMixture& b) { return multiply(a, b); }, py::arg("a"),
      py::arg("b"), "The normalized product of two mixtures (eq. 13, exact weights): N x M components");
}

}  // namespace bmm::python
