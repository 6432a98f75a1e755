// Engine stages on their own: mixture reduction (Runnalls' greedy merge, pruning) and resampling
// (four schemes, 100k particles), on 1 and 2 threads (tbb::global_control caps the worker count).
//
//   bench_engine_stages --benchmark_min_time=0.5 --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Reduction inputs, seeded: 28 components with Haar-random bases and concentrations uniform in
// [-900, -27] (the size of the paper's view model), and the exact product (eq. 13: weights times
// the pair integrals) of those 28 with 10 more such components: 280 components, the M+R posterior
// before reduction with N_max = 10. Resampling input: 100k log-weights ~ N(0, 3^2) (an ESS of ~1%
// of M, a peaked SMC likelihood), M' = 100k.
#include "bmm/engine/reduction.hpp"
#include "bmm/engine/resampling.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/mixture.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/global_control.h>

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace {

bmm::BinghamMixture random_mixture(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> kappa(-900.0, -27.0), weight(0.2, 1.0);
  std::vector<double> w(n);
  std::vector<bmm::Bingham> c;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Matrix4d G;
    for (int k = 0; k < 16; ++k) G(k) = normal(rng);
    const Eigen::Matrix4d V = Eigen::HouseholderQR<Eigen::Matrix4d>(G).householderQ();
    c.emplace_back(Eigen::Vector3d(kappa(rng), kappa(rng), kappa(rng)), V);
    w[i] = weight(rng);
  }
  return bmm::BinghamMixture::from_unnormalized(std::move(w), std::move(c));
}

/// Eq. 13: every pair's normalized product, weighted alpha_i beta_j Int B_i B_j (in log space).
bmm::BinghamMixture product(const bmm::BinghamMixture& a, const bmm::BinghamMixture& b) {
  std::vector<double> log_w;
  std::vector<bmm::Bingham> c;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) {
      const bmm::BinghamProduct p = bmm::multiply(a.component(i), b.component(j));
      log_w.push_back(std::log(a.weight(i)) + std::log(b.weight(j)) + p.log_integral);
      c.push_back(p.product);
    }
  return bmm::BinghamMixture::from_log_weights(log_w, std::move(c));
}

const bmm::BinghamMixture& mixture_28() {
  static const bmm::BinghamMixture m = random_mixture(28, 2024);
  return m;
}
const bmm::BinghamMixture& mixture_280() {
  static const bmm::BinghamMixture m = product(mixture_28(), random_mixture(10, 7));
  return m;
}

void reduce(benchmark::State& state, bmm::MixtureReducer& reducer, const bmm::BinghamMixture& input) {
  const auto threads = static_cast<std::size_t>(state.range(0));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  for (auto _ : state) {
    bmm::BinghamMixture out = reducer.reduce(input, 10);
    benchmark::DoNotOptimize(out.weights().data());
  }
  const bmm::ReductionSummary& s = reducer.summary();
  state.counters["merges"] = static_cast<double>(s.merges);
  state.counters["costs"] = static_cast<double>(s.cost_evaluations);
  state.counters["total_cost"] = s.total_cost;
  state.counters["removed"] = static_cast<double>(s.removed);
  state.SetLabel(std::string(reducer.name()) + " " + std::to_string(input.size()) + "->10");
}

void BM_Runnalls_28_to_10(benchmark::State& state) {
  bmm::RunnallsReducer r;
  reduce(state, r, mixture_28());
}
void BM_Runnalls_280_to_10(benchmark::State& state) {
  bmm::RunnallsReducer r;
  reduce(state, r, mixture_280());
}
/// The full greedy (negligible_weight = 0): also orders the merges of the ~256 negligible products.
void BM_Runnalls_280_to_10_full(benchmark::State& state) {
  bmm::RunnallsReducer r({.negligible_weight = 0});
  reduce(state, r, mixture_280());
}
void BM_Pruning_280_to_10(benchmark::State& state) {
  bmm::PruningReducer r;
  reduce(state, r, mixture_280());
}
BENCHMARK(BM_Runnalls_28_to_10)->ArgNames({"threads"})->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Runnalls_280_to_10)->ArgNames({"threads"})->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Runnalls_280_to_10_full)->ArgNames({"threads"})->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Pruning_280_to_10)->ArgNames({"threads"})->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();

constexpr std::size_t kParticles = 100000;

const std::vector<double>& log_weights() {
  static const std::vector<double> l = [] {
    std::mt19937_64 rng(11);
    std::normal_distribution<double> normal(0.0, 3.0);
    std::vector<double> v(kParticles);
    for (double& x : v) x = normal(rng);
    return v;
  }();
  return l;
}

void BM_Resample(benchmark::State& state) {
  const auto scheme = static_cast<bmm::ResamplingScheme>(state.range(0));
  const auto threads = static_cast<std::size_t>(state.range(1));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  bmm::Resampler resampler({.scheme = scheme});
  resampler.reserve(kParticles, kParticles);
  std::vector<std::uint32_t> ancestors(kParticles);
  std::uint64_t seed = 1;
  bmm::ResamplingSummary s;
  for (auto _ : state) {
    s = resampler.resample(log_weights(), seed++, 0, ancestors);
    benchmark::DoNotOptimize(ancestors.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kParticles));
  state.counters["ess"] = s.effective_sample_size;
  state.SetLabel(std::string(bmm::to_string(scheme)) + " threads=" + std::to_string(threads));
}
BENCHMARK(BM_Resample)
    ->ArgNames({"scheme", "threads"})
    ->ArgsProduct({{0, 1, 2, 3}, {1, 2}})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

/// For scale: the textbook systematic resampler (std::exp, one running sum, a branchy merge walk),
/// single-threaded, same input.
void BM_ResampleSystematicTextbook(benchmark::State& state) {
  const std::vector<double>& l = log_weights();
  std::vector<double> C(kParticles);
  std::vector<std::uint32_t> ancestors(kParticles);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (auto _ : state) {
    const double top = *std::max_element(l.begin(), l.end());
    double sum = 0;
    for (std::size_t i = 0; i < kParticles; ++i) C[i] = sum += std::exp(l[i] - top);
    const double step = sum / kParticles, u = unit(rng);
    std::size_t i = 0;
    for (std::size_t j = 0; j < kParticles; ++j) {
      const double t = (j + u) * step;
      while (i + 1 < kParticles && C[i] <= t) ++i;
      ancestors[j] = static_cast<std::uint32_t>(i);
    }
    benchmark::DoNotOptimize(ancestors.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kParticles));
}
BENCHMARK(BM_ResampleSystematicTextbook)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
