// bmm.SmcFilter and bmm.MultiplyReduceFilter: step(measurement) -> StepSummary, predict, posterior,
// particles (SMC), map_estimate; the options as keyword arguments. Each call that runs a filter
// releases the GIL, so filters in Python threads run side by side (each filter is used by one
// thread at a time, as in C++).
#include "arrays.hpp"
#include "bindings.hpp"
#include "stages.hpp"

#include "bmm/engine/filters.hpp"

#include <pybind11/stl.h>

#include <optional>
#include <string>

namespace bmm::python {
namespace {

Quaternion rotation_of(const py::object& u) {
  const auto a = as_doubles(as_array(u, "u"), "u");
  if (!(a.ndim() == 1 && a.shape(0) == 4)) throw std::invalid_argument("u: shape " + shape_of(a) + "; expected (4,)");
  return quaternions<double>(a, 1, "u").view()[0];
}

Precision precision_of(const std::string& p) {
  if (p == "float32") return Precision::float32;
  if (p == "float64") return Precision::float64;
  throw std::invalid_argument("weighting_precision: '" + p + "' is not one of float32, float64");
}

// The option names of the Python constructors, as the C++ enumerators are spelled.
ResamplingScheme resampling_of(const std::string& s) {
  if (s == "systematic") return ResamplingScheme::systematic;
  if (s == "multinomial") return ResamplingScheme::multinomial;
  if (s == "stratified") return ResamplingScheme::stratified;
  if (s == "residual") return ResamplingScheme::residual;
  throw std::invalid_argument("resampling: '" + s + "' is not one of systematic, multinomial, stratified, residual");
}

MixtureFitMethod fit_of(const std::string& s) {
  if (s == "sample_consensus") return MixtureFitMethod::sample_consensus;
  if (s == "em") return MixtureFitMethod::em;
  throw std::invalid_argument("fit: '" + s + "' is not one of sample_consensus, em");
}

SamplingMethod sampling_of(const std::string& s) {
  if (s == "exact") return SamplingMethod::exact;
  if (s == "mh") return SamplingMethod::metropolis_hastings;
  throw std::invalid_argument("sampling: '" + s + "' is not one of exact, mh");
}

ReductionMethod reduction_of(const std::string& s) {
  if (s == "runnalls") return ReductionMethod::runnalls;
  if (s == "pruning") return ReductionMethod::pruning;
  throw std::invalid_argument("reduction: '" + s + "' is not one of runnalls, pruning");
}

// The filter methods shared by both classes.
template <class Filter, class Class>
void bind_common(Class& c) {
  c.def(
       "step",
       [](Filter& f, const BinghamMixture& measurement) {
         py::gil_scoped_release release;
         return f.step(measurement);
       },
       py::arg("measurement"), "Fuses one measurement (its likelihood mixture over q); returns the step's summary")
      .def(
          "predict",
          [](Filter& f, const py::object& u, const std::optional<Bingham>& noise) {
            const Quaternion q = rotation_of(u);
            py::gil_scoped_release release;
            if (noise) f.predict(q, *noise);
            else f.predict(q);
          },
          py::arg("u"), py::arg("noise") = py::none(),
          "x -> n o u o x before the next step (noise: a Bingham, e.g. gaussian_noise(-2000); None: u alone, exact)")
      .def(
          "reset",
          [](Filter& f) {
            py::gil_scoped_release release;
            f.reset();
          },
          "Back to the uniform prior")
      .def(
          "reset",
          [](Filter& f, const BinghamMixture& prior) {
            py::gil_scoped_release release;
            f.reset(prior);
          },
          py::arg("prior"), "Start from `prior`")
      .def_property_readonly("posterior", [](const Filter& f) { return f.posterior(); }, "The posterior mixture (a copy)")
      .def_property_readonly("steps", &Filter::steps)
      .def_property_readonly("last_summary", [](const Filter& f) { return f.last_summary(); })
      .def(
          "map_estimate",
          [](const Filter& f, std::size_t samples, std::uint64_t seed) { return map_estimate(f.posterior(), samples, seed); },
          py::arg("samples") = 50000, py::arg("seed") = 0, "The MAP of the posterior (BinghamMixture.map_estimate)");
}

}  // namespace

void bind_filters(py::module_& m) {
  py::class_<StepSummary>(m, "StepSummary", "What one step did (times in seconds)")
      .def_readonly("step", &StepSummary::step)
      .def_readonly("seconds", &StepSummary::seconds)
      .def_readonly("weighting_seconds", &StepSummary::weighting_seconds)
      .def_readonly("resampling_seconds", &StepSummary::resampling_seconds)
      .def_readonly("fit_seconds", &StepSummary::fit_seconds)
      .def_readonly("sampling_seconds", &StepSummary::sampling_seconds)
      .def_readonly("product_seconds", &StepSummary::product_seconds)
      .def_readonly("reduction_seconds", &StepSummary::reduction_seconds)
      .def_readonly("effective_sample_size", &StepSummary::effective_sample_size)
      .def_readonly("components", &StepSummary::components)
      .def_readonly("components_before_reduction", &StepSummary::components_before_reduction)
      .def_readonly("threads_requested", &StepSummary::threads_requested)
      .def_readonly("threads_used", &StepSummary::threads_used);

  py::class_<SmcFilter> smc(m, "SmcFilter",
                            "The SMC filter (II.C.2): particles, seed, threads (0: all cores), weighting_precision\n"
                            "('float32' or 'float64'), the built-in stages' methods resampling ('systematic',\n"
                            "'multinomial', 'stratified', 'residual'), fit ('sample_consensus', 'em'), sampling\n"
                            "('exact', 'mh'); the same seed gives the same result on any thread count.\n"
                            "Stages written in Python replace the built-in ones: resampler.resample(particles, log_weights,\n"
                            "seed) -> offspring counts (M,); fitter.fit(samples, weights, seed) -> BinghamMixture (at most\n"
                            "fitter.max_components, default DEFAULT_FITTER_COMPONENTS); sampler.sample(posterior, n, seed)\n"
                            "-> (n, 4) unit quaternions.");
  smc.def(py::init([](std::size_t particles, std::uint64_t seed, int threads, const std::string& precision,
                       const std::string& resampling, const std::string& fit, const std::string& sampling,
                       const py::object& resampler, const py::object& fitter, const py::object& sampler) {
            SmcOptions o;
            o.particles = particles;
            o.seed = seed;
            o.threads = threads;
            o.weighting_precision = precision_of(precision);
            o.resampling.scheme = resampling_of(resampling);
            o.fit.method = fit_of(fit);
            o.sampling.method = sampling_of(sampling);
            SmcStages stages = smc_stages(resampler, fitter, sampler);
            py::gil_scoped_release release;  // the constructor draws the first prior (a Python sampler takes the GIL)
            return std::make_unique<SmcFilter>(o, std::move(stages));
          }),
          py::arg("particles") = SmcOptions{}.particles, py::arg("seed") = 0, py::arg("threads") = 0,
          py::arg("weighting_precision") = "float32", py::arg("resampling") = "systematic",
          py::arg("fit") = "sample_consensus", py::arg("sampling") = "exact", py::arg("resampler") = py::none(),
          py::arg("fitter") = py::none(), py::arg("sampler") = py::none())
      .def_property_readonly("particles", [](const SmcFilter& f) { return to_rows(f.particles()); },
                             "The particles, an (M, 4) array (a copy)");
  bind_common<SmcFilter>(smc);

  py::class_<MultiplyReduceFilter> mr(m, "MultiplyReduceFilter",
                                      "Multiply & reduce (II.C.1): exact product weights, Runnalls reduction to n_max\n"
                                      "components (reduction 'runnalls' or 'pruning'; exact_product_weights=False drops the\n"
                                      "product integrals, as the older C library did); threads (0: all cores);\n"
                                      "measurement_capacity: room reserved now for measurements of up to that many\n"
                                      "components (no step up to it allocates). A reducer\n"
                                      "written in Python replaces the built-in one:\n"
                                      "reducer.reduce(mixture, n_max) -> BinghamMixture of 1..n_max components.");
  mr.def(py::init([](std::size_t n_max, int threads, const std::string& reduction, bool exact_product_weights,
                      const py::object& reducer, std::size_t measurement_capacity) {
           MultiplyReduceOptions o;
           o.n_max = n_max;
           o.threads = threads;
           o.reduction.method = reduction_of(reduction);
           o.exact_product_weights = exact_product_weights;
           o.measurement_capacity = measurement_capacity;
           MultiplyReduceStages stages = multiply_reduce_stages(reducer);
           py::gil_scoped_release release;
           return std::make_unique<MultiplyReduceFilter>(o, std::move(stages));
         }),
         py::arg("n_max") = MultiplyReduceOptions{}.n_max, py::arg("threads") = 0, py::arg("reduction") = "runnalls",
         py::arg("exact_product_weights") = true, py::arg("reducer") = py::none(), py::arg("measurement_capacity") = 0);
  bind_common<MultiplyReduceFilter>(mr);
}

}  // namespace bmm::python
