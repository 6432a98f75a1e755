// A user's own stages plugged into both filters, built against the installed package only.
//
// The stages here wrap the built-in ones (a resampler that also checks the resampled set, a fitter
// that also counts its fits) or re-implement one from scratch (a reducer that keeps the n_max
// heaviest components, which is what the built-in pruning reducer does), so that their results are
// known: the program checks them against filters with the same stages built in and exits non-zero on
// any difference.
#include <bmm/engine/filters.hpp>
#include <bmm/engine/particle_resampler.hpp>
#include <bmm/engine/prior_sampler.hpp>
#include <bmm/models/measurement_models.hpp>
#include <bmm/models/sampling.hpp>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <vector>

namespace {

/// Systematic resampling (the built-in scheme), checking what it hands to the fit.
class CheckedResampler final : public bmm::ParticleResampler {
 public:
  void reserve(std::size_t particles) override { inner_.reserve(particles); }
  bmm::ResampledSet resample(bmm::QuaternionSpan<double> particles, std::span<const double> log_weights,
                             std::uint64_t seed) override {
    const bmm::ResampledSet set = inner_.resample(particles, log_weights, seed);
    const double copies = std::accumulate(set.multiplicity.begin(), set.multiplicity.end(), 0.0);
    if (copies != static_cast<double>(particles.size())) throw std::logic_error("copy counts do not sum to M");
    return set;
  }
  const bmm::ResamplingSummary& summary() const override { return inner_.summary(); }
  const char* name() const override { return "checked_systematic"; }

 private:
  bmm::SchemeResampler inner_;
};

/// The built-in sample-consensus fit, counting its calls.
class CountingFitter final : public bmm::MixtureFitter {
 public:
  using bmm::MixtureFitter::fit;
  void fit(bmm::QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed,
           bmm::BinghamMixture& out) override {
    ++fits;
    inner_.fit(samples, weights, seed, out);
  }
  void reserve(std::size_t max_samples, bool weighted) override { inner_.reserve(max_samples, weighted); }
  std::size_t max_components() const override { return inner_.max_components(); }
  const bmm::MixtureFitSummary& summary() const override { return inner_.summary(); }
  const char* name() const override { return "counting_consensus"; }
  int fits = 0;

 private:
  bmm::SampleConsensusFitter inner_;
};

/// Keeps the n_max heaviest components (ties: the lower index), in input order, renormalized.
class KeepHeaviestReducer final : public bmm::MixtureReducer {
 public:
  const char* name() const override { return "keep_heaviest"; }
  void reserve(std::size_t max_components) override {
    bmm::MixtureReducer::reserve(max_components);
    order_.reserve(max_components);
    weights_.reserve(max_components);
    components_.reserve(max_components);
  }

 protected:
  void reduce_components(const bmm::BinghamMixture& m, std::size_t n_max, bmm::ReductionSummary& summary,
                         std::span<std::uint32_t> assignment, bmm::BinghamMixture& out) override {
    order_.resize(m.size());
    std::iota(order_.begin(), order_.end(), 0u);
    std::stable_sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) { return m.weight(a) > m.weight(b); });
    const std::size_t keep = std::min(n_max, m.size());
    std::sort(order_.begin(), order_.begin() + static_cast<std::ptrdiff_t>(keep));
    weights_.clear();
    components_.clear();
    for (std::size_t k = 0; k < keep; ++k) {
      weights_.push_back(m.weight(order_[k]));
      components_.push_back(m.component(order_[k]));
      assignment[order_[k]] = static_cast<std::uint32_t>(k);
    }
    summary.removed = m.size() - keep;
    out.assign_unnormalized(weights_, components_);
  }

 private:
  std::vector<std::uint32_t> order_;
  std::vector<double> weights_;
  std::vector<bmm::Bingham> components_;
};

bool same(const bmm::BinghamMixture& a, const bmm::BinghamMixture& b, double weight_tolerance) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::abs(a.weight(i) - b.weight(i)) > weight_tolerance || a.component(i).kappa() != b.component(i).kappa() ||
        a.component(i).basis() != b.component(i).basis())
      return false;
  return true;
}

}  // namespace

int main() {
  const bmm::Quaternion truth = bmm::Quaternion(0.8, 0.2, -0.4, 0.4).normalized();
  const bmm::GaussianMeasurementModel model;
  bmm::SmcOptions so;
  so.particles = 20000;
  so.threads = 2;
  auto fitter = std::make_shared<CountingFitter>();
  bmm::SmcFilter smc_builtin(so);
  bmm::SmcFilter smc_user(so, {.resampler = std::make_shared<CheckedResampler>(), .fitter = fitter});

  bmm::MultiplyReduceOptions mo;
  mo.n_max = 5;
  mo.reduction.method = bmm::ReductionMethod::pruning;
  bmm::MultiplyReduceFilter mr_builtin(mo);
  bmm::MultiplyReduceFilter mr_user(mo, {.reducer = std::make_shared<KeepHeaviestReducer>()});

  bool ok = true;
  bmm::BinghamMixture z;
  const bmm::QuaternionArray<double> noise = bmm::sample(bmm::gaussian_noise(-1200), 5, 11);
  for (std::size_t t = 0; t < noise.size(); ++t) {
    model.measurement_mixture((noise[t] * truth).normalized(), z);
    smc_builtin.step(z);
    smc_user.step(z);
    mr_builtin.step(z);
    mr_user.step(z);
    ok = ok && same(smc_user.posterior(), smc_builtin.posterior(), 0) &&
         same(mr_user.posterior(), mr_builtin.posterior(), 1e-14);
  }
  ok = ok && fitter->fits == 5 && std::string(smc_user.last_summary().fit.fitter) == "sample_consensus" &&
       std::string(mr_user.last_summary().reduction.reducer) == "keep_heaviest";
  std::printf("custom_stages: %s (SMC with a user resampler and fitter, M+R with a user reducer, %d fits)\n",
              ok ? "same posteriors as the built-in stages" : "DIFFERENT from the built-in stages", fitter->fits);
  return ok ? 0 : 1;
}
