// The filters' stages from Python: bmm.reduce_runnalls (the built-in reduction, eq. 14), and
// stages written in Python, wrapped here as the C++ stage interfaces (engine/*.hpp) so that a filter
// calls them where it calls its own. A Python stage is any object with the method:
//   reducer.reduce(mixture, n_max) -> BinghamMixture (1..n_max components)
//   fitter.fit(samples (N, 4), weights (N,), seed) -> BinghamMixture (at most fitter.max_components,
//       default kDefaultPythonFitterComponents)
//   resampler.resample(particles (N, 4), log_weights (N,), seed) -> offspring counts (N,) >= 0, sum N
//   sampler.sample(posterior, n, seed) -> (n, 4) unit quaternions
// The filter calls them from its arena with the GIL released; each call takes the GIL, so a Python
// stage runs one call at a time. What a stage returns is checked (shape, finiteness, unit norm,
// counts) and refused with std::invalid_argument naming the stage; its exceptions reach the caller
// of step() as they were raised, and the filter keeps its state from before the step.
#include "stages.hpp"

#include "arrays.hpp"
#include "bindings.hpp"

#include "bmm/engine/reduction.hpp"

#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace bmm::python {
namespace {

/// Holds a Python object; releases it with the GIL held, whichever thread destroys the stage.
class PythonObject {
 public:
  explicit PythonObject(py::object o)
      : o_(std::move(o)), type_name_(py::str(py::type::of(o_).attr("__name__"))) {}
  PythonObject(const PythonObject&) = delete;
  PythonObject& operator=(const PythonObject&) = delete;
  ~PythonObject() {
    py::gil_scoped_acquire gil;
    o_ = py::object();
  }
  const py::object& get() const { return o_; }
  /// "ClassName.method", for messages.
  std::string where(const char* method) const { return type_name_ + "." + method + "()"; }

 private:
  py::object o_;
  std::string type_name_;
};

BinghamMixture as_mixture(const py::object& result, const std::string& where) {
  try {
    return result.cast<BinghamMixture>();
  } catch (const py::cast_error&) {
    throw std::invalid_argument(where + " returned " + std::string(py::str(py::type::of(result).attr("__name__"))) +
                                "; expected a bmm.BinghamMixture");
  }
}

void check_method(const py::object& o, const char* method, const char* role) {
  if (!py::hasattr(o, method) || !PyCallable_Check(o.attr(method).ptr()))
    throw py::type_error(std::string(role) + ": " + std::string(py::str(py::type::of(o).attr("__name__"))) +
                         " has no method " + method + "()");
}

py::array_t<double> doubles(std::span<const double> v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

class PythonReducer final : public MixtureReducer {
 public:
  explicit PythonReducer(py::object o) : o_(std::move(o)) {}
  const char* name() const override { return "python"; }

 protected:
  void reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary&,
                         std::span<std::uint32_t>, BinghamMixture& out) override {
    const std::string where = o_.where("reduce");
    py::gil_scoped_acquire gil;
    BinghamMixture r = as_mixture(o_.get().attr("reduce")(mixture, n_max), where);
    if (r.empty() || r.size() > n_max)
      throw std::invalid_argument(where + " returned " + std::to_string(r.size()) + " components; expected 1 to " +
                                  std::to_string(n_max) + " (n_max)");
    out = std::move(r);
  }

 private:
  PythonObject o_;
};

class PythonFitter final : public MixtureFitter {
 public:
  explicit PythonFitter(py::object o) : o_(std::move(o)) {
    max_components_ = kDefaultPythonFitterComponents;
    if (py::hasattr(o_.get(), "max_components")) {
      const long long k = o_.get().attr("max_components").cast<long long>();
      if (k < 1) throw std::invalid_argument("fitter.max_components = " + std::to_string(k) + "; expected >= 1");
      max_components_ = static_cast<std::size_t>(k);
    }
  }
  using MixtureFitter::fit;
  void fit(QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed,
           BinghamMixture& out) override {
    const auto start = std::chrono::steady_clock::now();
    const std::string where = o_.where("fit");
    py::gil_scoped_acquire gil;
    const py::object w = weights.empty() ? py::object(py::none()) : py::object(doubles(weights));
    BinghamMixture r = as_mixture(o_.get().attr("fit")(to_rows(samples), w, seed), where);
    if (r.empty() || r.size() > max_components_)
      throw std::invalid_argument(where + " returned " + std::to_string(r.size()) + " components; expected 1 to " +
                                  std::to_string(max_components_) + " (its max_components)");
    summary_ = MixtureFitSummary{};
    summary_.fitter = name();
    summary_.samples = samples.size();
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (r.components()[i].is_uniform()) summary_.uniform_weight += r.weights()[i];
      else ++summary_.components;
    }
    out = std::move(r);
    summary_.converged = true;
    summary_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  void reserve(std::size_t, bool) override {}
  std::size_t max_components() const override { return max_components_; }
  const MixtureFitSummary& summary() const override { return summary_; }
  const char* name() const override { return "python"; }

 private:
  PythonObject o_;
  std::size_t max_components_;
  MixtureFitSummary summary_;
};

class PythonResampler final : public ParticleResampler {
 public:
  explicit PythonResampler(py::object o) : o_(std::move(o)) {}
  void reserve(std::size_t) override {}
  ResampledSet resample(QuaternionSpan<double> particles, std::span<const double> log_weights,
                        std::uint64_t seed) override {
    const std::string where = o_.where("resample");
    const std::size_t n = particles.size();
    summarize(log_weights);
    py::gil_scoped_acquire gil;
    const py::object result = o_.get().attr("resample")(to_rows(particles), doubles(log_weights), seed);
    const auto counts = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(result);
    if (!counts || counts.ndim() != 1 || static_cast<std::size_t>(counts.shape(0)) != n)
      throw std::invalid_argument(where + " returned " + (counts ? "shape " + shape_of(counts) : "no integer array") +
                                  "; expected (" + std::to_string(n) + ",) offspring counts");
    const std::int64_t* c = counts.data();
    std::uint64_t total = 0;
    std::size_t distinct = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (c[i] < 0)
        throw std::invalid_argument(where + ": count " + std::to_string(i) + " is " + std::to_string(c[i]) +
                                    "; expected >= 0");
      if (c[i] > 0 && log_weights[i] == -std::numeric_limits<double>::infinity())
        throw std::invalid_argument(where + ": particle " + std::to_string(i) +
                                    " has weight 0 (log-weight -inf) but copies; expected none");
      total += static_cast<std::uint64_t>(c[i]);
      distinct += c[i] > 0;
    }
    if (total != n)
      throw std::invalid_argument(where + ": the counts sum to " + std::to_string(total) + "; expected " +
                                  std::to_string(n) + " (one offspring per particle)");
    ancestors_.resize(distinct);
    multiplicity_.resize(distinct);
    const MutableQuaternionSpan<double> a = ancestors_.mutable_view();
    for (std::size_t i = 0, k = 0; i < n; ++i)
      if (c[i] > 0) {
        a.w[k] = particles.w[i];
        a.x[k] = particles.x[i];
        a.y[k] = particles.y[i];
        a.z[k] = particles.z[i];
        multiplicity_[k++] = static_cast<double>(c[i]);
      }
    summary_.offspring = n;
    summary_.distinct = distinct;
    return {ancestors_.view(), multiplicity_};
  }
  const ResamplingSummary& summary() const override { return summary_; }
  const char* name() const override { return "python"; }

 private:
  // The effective sample size and total weight of the input, as the built-in stage reports them.
  void summarize(std::span<const double> l) {
    summary_ = ResamplingSummary{};
    summary_.particles = l.size();
    double top = -std::numeric_limits<double>::infinity();
    for (const double v : l) {
      top = std::max(top, v);
      summary_.zero_weight += v == -std::numeric_limits<double>::infinity();
    }
    if (!std::isfinite(top)) throw std::invalid_argument("python resampler: every log-weight is -inf; expected one finite");
    double s = 0, s2 = 0;
    for (const double v : l) {
      const double w = std::exp(v - top);
      s += w;
      s2 += w * w;
    }
    summary_.effective_sample_size = s * s / s2;
    summary_.log_total_weight = top + std::log(s);
  }

  PythonObject o_;
  QuaternionArray<double> ancestors_;
  std::vector<double> multiplicity_;
  ResamplingSummary summary_;
};

class PythonSampler final : public PriorSampler {
 public:
  explicit PythonSampler(py::object o) : o_(std::move(o)) {}
  void reserve(std::size_t) override {}
  void sample(const BinghamMixture& posterior, std::uint64_t seed, MutableQuaternionSpan<double> out) override {
    const std::string where = o_.where("sample");
    const std::size_t n = out.size();
    py::gil_scoped_acquire gil;
    const py::object result = o_.get().attr("sample")(posterior, n, seed);
    const auto q = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(result);
    if (!q || q.ndim() != 2 || static_cast<std::size_t>(q.shape(0)) != n || q.shape(1) != 4)
      throw std::invalid_argument(where + " returned " + (q ? "shape " + shape_of(q) : "no float array") +
                                  "; expected (" + std::to_string(n) + ", 4) unit quaternions");
    const QuaternionArray<double> checked = quaternions<double>(q, n, where + " result");
    const QuaternionSpan<double> c = checked.view();
    std::copy(c.w.begin(), c.w.end(), out.w.begin());
    std::copy(c.x.begin(), c.x.end(), out.x.begin());
    std::copy(c.y.begin(), c.y.end(), out.y.begin());
    std::copy(c.z.begin(), c.z.end(), out.z.begin());
    summary_ = MixtureSamplingSummary{};
    summary_.samples = n;
    summary_.proposals = summary_.accepted = n;
  }
  const MixtureSamplingSummary& summary() const override { return summary_; }
  const char* name() const override { return "python"; }

 private:
  PythonObject o_;
  MixtureSamplingSummary summary_;
};

}  // namespace

SmcStages smc_stages(const py::object& resampler, const py::object& fitter, const py::object& sampler) {
  SmcStages s;
  if (!resampler.is_none()) {
    check_method(resampler, "resample", "resampler");
    s.resampler = std::make_shared<PythonResampler>(resampler);
  }
  if (!fitter.is_none()) {
    check_method(fitter, "fit", "fitter");
    s.fitter = std::make_shared<PythonFitter>(fitter);
  }
  if (!sampler.is_none()) {
    check_method(sampler, "sample", "sampler");
    s.sampler = std::make_shared<PythonSampler>(sampler);
  }
  return s;
}

MultiplyReduceStages multiply_reduce_stages(const py::object& reducer) {
  MultiplyReduceStages s;
  if (!reducer.is_none()) {
    check_method(reducer, "reduce", "reducer");
    s.reducer = std::make_shared<PythonReducer>(reducer);
  }
  return s;
}

void bind_stages(py::module_& m) {
  m.def(
      "reduce_runnalls",
      [](const BinghamMixture& mixture, std::size_t n_max) {
        py::gil_scoped_release release;
        return make_reducer()->reduce(mixture, n_max);
      },
      py::arg("mixture"), py::arg("n_max"),
      "Runnalls' greedy reduction (eq. 14): at most n_max components, the pair of least merge cost merged\n"
      "(moment-matched) until n_max remain; the M+R filter's built-in reduction");
  m.attr("DEFAULT_FITTER_COMPONENTS") = kDefaultPythonFitterComponents;
}

}  // namespace bmm::python
