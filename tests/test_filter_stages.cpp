// Injected stages and the filter lifecycle: user stages plugged into both filters give the built-in
// stages' results bit for bit when they compute the same thing; a stage that throws leaves the filter
// as it was before the step (strong guarantee); reset() repeats a new filter; reset(prior) starts
// from the given prior.
#include "bmm/engine/filters.hpp"

#include "bmm/models/measurement_models.hpp"
#include "bmm/models/mixture_product.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <vector>

using namespace bmm;

namespace {

/// Three rotation measurements of one object under the default p_G model.
std::vector<BinghamMixture> measurements() {
  const GaussianMeasurementModel model;
  std::vector<BinghamMixture> z;
  for (const Quaternion& q : {Quaternion(0.5, 0.5, 0.5, 0.5), Quaternion(0.52, 0.5, 0.48, 0.5).normalized(),
                              Quaternion(0.5, 0.47, 0.5, 0.53).normalized()})
    z.push_back(model.measurement_mixture(q));
  return z;
}

void check_same(const BinghamMixture& a, const BinghamMixture& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CAPTURE(i);
    CHECK(a.weight(i) == b.weight(i));
    CHECK(a.component(i).kappa() == b.component(i).kappa());
    CHECK(a.component(i).basis() == b.component(i).basis());
  }
}

void check_same(QuaternionSpan<double> a, QuaternionSpan<double> b) {
  REQUIRE(a.size() == b.size());
  CHECK(std::equal(a.w.begin(), a.w.end(), b.w.begin()));
  CHECK(std::equal(a.x.begin(), a.x.end(), b.x.begin()));
  CHECK(std::equal(a.y.begin(), a.y.end(), b.y.begin()));
  CHECK(std::equal(a.z.begin(), a.z.end(), b.z.begin()));
}

/// Counts calls and throws on the call numbered `throw_on` (1-based; 0: never).
struct Trigger {
  int calls = 0;
  int throw_on = 0;
  void fire(const char* stage) {
    if (++calls == throw_on) throw std::runtime_error(std::string(stage) + " failed on purpose");
  }
};

/// User stages that delegate to a built-in one (so their results are known) and can throw.
struct DelegatingResampler final : ParticleResampler {
  SchemeResampler inner;
  Trigger trigger;
  void reserve(std::size_t m) override { inner.reserve(m); }
  ResampledSet resample(QuaternionSpan<double> p, std::span<const double> l, std::uint64_t seed) override {
    trigger.fire("resampler");
    return inner.resample(p, l, seed);
  }
  const ResamplingSummary& summary() const override { return inner.summary(); }
  const char* name() const override { return "user_resampler"; }
};

struct DelegatingFitter final : MixtureFitter {
  SampleConsensusFitter inner;
  Trigger trigger;
  using MixtureFitter::fit;
  void fit(QuaternionSpan<double> s, std::span<const double> w, std::uint64_t seed, BinghamMixture& out) override {
    inner.fit(s, w, seed, out);  // writes `out` (the filter's scratch) before failing
    trigger.fire("fitter");
  }
  void reserve(std::size_t n, bool weighted) override { inner.reserve(n, weighted); }
  std::size_t max_components() const override { return inner.max_components(); }
  const MixtureFitSummary& summary() const override { return inner.summary(); }
  const char* name() const override { return "user_fitter"; }
};

struct DelegatingSampler final : PriorSampler {
  MixturePriorSampler inner;
  Trigger trigger;
  void reserve(std::size_t n) override { inner.reserve(n); }
  void sample(const BinghamMixture& m, std::uint64_t seed, MutableQuaternionSpan<double> out) override {
    inner.sample(m, seed, out);  // writes `out` (the filter's scratch) before failing
    trigger.fire("sampler");
  }
  const MixtureSamplingSummary& summary() const override { return inner.summary(); }
  const char* name() const override { return "user_sampler"; }
};

/// A reducer written from scratch: keeps the n_max heaviest components (ties: lower index) and
/// renormalizes — what the built-in PruningReducer documents.
struct KeepHeaviest final : MixtureReducer {
  Trigger trigger;
  std::vector<std::uint32_t> order;
  std::vector<double> weights;
  std::vector<Bingham> components;
  const char* name() const override { return "keep_heaviest"; }

 protected:
  void reduce_components(const BinghamMixture& m, std::size_t n_max, ReductionSummary& summary,
                         std::span<std::uint32_t> assignment, BinghamMixture& out) override {
    trigger.fire("reducer");
    order.resize(m.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return m.weight(a) > m.weight(b); });
    const std::size_t keep = std::min(n_max, m.size());
    std::sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(keep));  // input order
    weights.clear();
    components.clear();
    double kept = 0;
    for (std::size_t k = 0; k < keep; ++k) {
      weights.push_back(m.weight(order[k]));
      components.push_back(m.component(order[k]));
      assignment[order[k]] = static_cast<std::uint32_t>(k);
      kept += m.weight(order[k]);
    }
    summary.removed = m.size() - keep;
    summary.removed_weight = 1 - kept;
    out.assign_unnormalized(weights, components);
  }
};

SmcOptions smc_options() {
  SmcOptions o;
  o.particles = 6000;
  o.seed = 7;
  o.threads = 2;
  return o;
}

}  // namespace

TEST_CASE("user stages in the SMC filter: the same results as the built-in stages, their summaries reported") {
  const auto z = measurements();
  SmcFilter builtin(smc_options());
  auto resampler = std::make_shared<DelegatingResampler>();
  auto fitter = std::make_shared<DelegatingFitter>();
  auto sampler = std::make_shared<DelegatingSampler>();
  SmcFilter user(smc_options(), {resampler, fitter, sampler});
  CHECK(std::string(user.resampler().name()) == "user_resampler");
  CHECK(std::string(user.fitter().name()) == "user_fitter");
  CHECK(std::string(user.sampler().name()) == "user_sampler");
  CHECK(std::string(builtin.resampler().name()) == "systematic");
  CHECK(std::string(builtin.fitter().name()) == "sample_consensus");
  CHECK(std::string(builtin.sampler().name()) == "exact");
  CHECK(sampler->trigger.calls == 1);  // the first prior
  check_same(user.particles(), builtin.particles());
  for (const BinghamMixture& m : z) {
    const StepSummary& a = builtin.step(m);
    const StepSummary& b = user.step(m);
    check_same(user.posterior(), builtin.posterior());
    check_same(user.particles(), builtin.particles());
    CHECK(b.resampling.distinct == resampler->inner.summary().distinct);
    CHECK(b.resampling.distinct == a.resampling.distinct);
    CHECK(b.resampling.distinct > 0);
    CHECK(b.effective_sample_size == a.effective_sample_size);
    CHECK(std::string(b.fit.fitter) == "sample_consensus");
    CHECK(b.fit.components == a.fit.components);
    CHECK(b.fit.components + (b.fit.uniform_weight > 0 ? 1 : 0) == user.posterior().size());
    CHECK(b.sampling.samples == smc_options().particles);
  }
  CHECK(resampler->trigger.calls == 3);
  CHECK(fitter->trigger.calls == 3);
  CHECK(sampler->trigger.calls == 4);
}

TEST_CASE("a user reducer in the M+R filter: a from-scratch pruning equals the built-in one") {
  const auto z = measurements();
  MultiplyReduceOptions o;
  o.n_max = 3;
  o.reduction.method = ReductionMethod::pruning;
  MultiplyReduceFilter builtin(o);
  auto reducer = std::make_shared<KeepHeaviest>();
  o.reduction.method = ReductionMethod::runnalls;  // ignored: the user's reducer is used
  MultiplyReduceFilter user(o, {reducer});
  CHECK(std::string(user.reducer().name()) == "keep_heaviest");
  for (const BinghamMixture& m : z) {
    builtin.step(m);
    const StepSummary& s = user.step(m);
    CHECK(s.reduction.input_components == s.components_before_reduction);
    CHECK(std::string(s.reduction.reducer) == "keep_heaviest");
    const BinghamMixture& a = builtin.posterior();
    const BinghamMixture& b = user.posterior();
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(b.weight(i) == doctest::Approx(a.weight(i)).epsilon(1e-14));
      CHECK(a.component(i).kappa() == b.component(i).kappa());
      CHECK(a.component(i).basis() == b.component(i).basis());
    }
  }
  CHECK(reducer->trigger.calls == 3);
}

TEST_CASE("a stage that throws leaves the SMC filter as it was before the step") {
  const auto z = measurements();
  SmcFilter reference(smc_options());
  for (const BinghamMixture& m : z) reference.step(m);
  for (int stage = 0; stage < 3; ++stage) {
    CAPTURE(stage);
    auto resampler = std::make_shared<DelegatingResampler>();
    auto fitter = std::make_shared<DelegatingFitter>();
    auto sampler = std::make_shared<DelegatingSampler>();
    // Each stage's second call of the steps fails (the sampler's first call is the first prior).
    if (stage == 0) resampler->trigger.throw_on = 2;
    if (stage == 1) fitter->trigger.throw_on = 2;
    if (stage == 2) sampler->trigger.throw_on = 3;
    SmcFilter f(smc_options(), {resampler, fitter, sampler});
    f.step(z[0]);
    const BinghamMixture posterior = f.posterior();
    const QuaternionArray<double> particles = [&] {
      QuaternionArray<double> copy(f.particles().size());
      for (std::size_t i = 0; i < copy.size(); ++i) copy.set(i, f.particles()[i]);
      return copy;
    }();
    CHECK_THROWS_WITH_AS(f.step(z[1]), doctest::Contains("failed on purpose"), std::runtime_error);
    CHECK(f.steps() == 1);
    CHECK(f.last_summary().step == 1);
    check_same(f.posterior(), posterior);
    check_same(f.particles(), particles.view());
    // The failed step is repeated as if it had never been tried: the reference's results.
    f.step(z[1]);
    f.step(z[2]);
    CHECK(f.steps() == 3);
    check_same(f.posterior(), reference.posterior());
    check_same(f.particles(), reference.particles());
  }
}

TEST_CASE("a reducer that throws leaves the M+R filter as it was before the step") {
  const auto z = measurements();
  MultiplyReduceOptions o;
  o.n_max = 2;
  auto reducer = std::make_shared<KeepHeaviest>();
  auto reference_reducer = std::make_shared<KeepHeaviest>();
  MultiplyReduceFilter reference(o, {reference_reducer});
  for (const BinghamMixture& m : z) reference.step(m);
  reducer->trigger.throw_on = 2;
  MultiplyReduceFilter f(o, {reducer});
  f.step(z[0]);
  const BinghamMixture before = f.posterior();
  CHECK_THROWS_WITH_AS(f.step(z[1]), doctest::Contains("reducer failed on purpose"), std::runtime_error);
  CHECK(f.steps() == 1);
  CHECK(f.last_summary().step == 1);
  check_same(f.posterior(), before);
  f.step(z[1]);
  f.step(z[2]);
  check_same(f.posterior(), reference.posterior());
}

TEST_CASE("reset() repeats a new filter, on both filters") {
  const auto z = measurements();
  SmcFilter fresh(smc_options()), reused(smc_options());
  for (const BinghamMixture& m : z) reused.step(m);
  reused.reset();
  CHECK(reused.steps() == 0);
  CHECK(reused.last_summary().step == 0);
  check_same(reused.posterior(), BinghamMixture(Bingham::uniform()));
  check_same(reused.particles(), fresh.particles());
  for (const BinghamMixture& m : z) {
    fresh.step(m);
    reused.step(m);
  }
  check_same(reused.posterior(), fresh.posterior());
  check_same(reused.particles(), fresh.particles());

  MultiplyReduceFilter mr_fresh, mr_reused;
  for (const BinghamMixture& m : z) mr_reused.step(m);
  mr_reused.reset();
  CHECK(mr_reused.steps() == 0);
  check_same(mr_reused.posterior(), BinghamMixture(Bingham::uniform()));
  for (const BinghamMixture& m : z) {
    mr_fresh.step(m);
    mr_reused.step(m);
  }
  check_same(mr_reused.posterior(), mr_fresh.posterior());
}

TEST_CASE("reset(prior): SMC particles follow the prior (scatter matrix within 5 standard errors)") {
  // A Bingham prior away from the identity: its scatter E[x x^T] from the normalizer's derivatives
  // against the particles' sample scatter. Each entry of x x^T lies in [-1, 1], so its sample mean's
  // standard error is at most 1 / sqrt(M); 5 of them: a false failure has probability < 1e-5 per entry.
  const Quaternion mode = Quaternion(0.3, -0.6, 0.2, 0.7).normalized();
  const Bingham prior_component = GaussianMeasurementModel({.kappa = -40}).measurement_mixture(mode).component(0);
  const BinghamMixture prior(prior_component);
  SmcOptions o = smc_options();
  o.particles = 40000;
  SmcFilter f(o);
  REQUIRE(f.prior_capacity() >= 1);
  f.reset(prior);
  CHECK(f.steps() == 0);
  check_same(f.posterior(), prior);
  const QuaternionSpan<double> p = f.particles();
  Eigen::Matrix4d scatter = Eigen::Matrix4d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector4d x = p[i].wxyz();
    scatter += x * x.transpose();
  }
  scatter /= static_cast<double>(p.size());
  const double tolerance = 5 / std::sqrt(static_cast<double>(p.size()));
  const Eigen::Matrix4d expected = prior.scatter();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) CHECK(std::abs(scatter(r, c) - expected(r, c)) < tolerance);
  CHECK_THROWS_WITH_AS(f.reset(BinghamMixture()), doctest::Contains("prior mixture is empty"), std::invalid_argument);
}

TEST_CASE("reset(prior): the M+R step is the reduced exact product of that prior and the measurement") {
  const auto z = measurements();
  const BinghamMixture prior = GaussianMeasurementModel({.kappa = -30}).measurement_mixture(Quaternion(0.6, 0.4, 0.4, 0.57).normalized());
  MultiplyReduceOptions o;
  o.n_max = 4;
  MultiplyReduceFilter f(o);
  f.step(z[0]);
  f.reset(prior);
  check_same(f.posterior(), prior);
  f.step(z[1]);
  // Independently: the free product of mixtures, then the built-in reducer.
  const BinghamMixture product = multiply(prior, z[1]);
  const BinghamMixture expected = make_reducer()->reduce(product, o.n_max);
  check_same(f.posterior(), expected);
  CHECK_THROWS_WITH_AS(f.reset(BinghamMixture()), doctest::Contains("prior mixture is empty"), std::invalid_argument);
}
