// Engine stages on their own: mixture reduction (Runnalls' greedy merge, pruning) and resampling
// (four schemes, 100k particles), on 1 and 2 threads (tbb::global_control caps the worker count).
//
//   bench_engine_stages --benchmark_min_time=0.5 --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Reduction inputs, seeded: 28 components with Haar-random bases and concentrations uniform in
// [-900, -27] (the size of the paper's view model), and the exact product (eq. 13: weights times
// the pair integrals) of those 28 with 10 more such components: 280 components, the M+R posterior
// before reduction with N_max = 10. The M+R filter step's reduction: the view-classification
// measurement of bench_filters (28 great-circle components, p = 0.7 on one view) times the
// 10-component prior that M+R holds after 3 such steps (280 components of comparable weights: no
// negligible ones), reduced by the lazy greedy and by the reference below (the full cost table,
// no lazy evaluation), which give the same merges.
// Resampling input: 100k log-weights ~ N(0, 3^2) (an ESS of ~1% of M, a peaked SMC likelihood),
// M' = 100k.
#include "bmm/engine/reduction.hpp"
#include "bmm/engine/resampling.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/mixture.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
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
  bmm::BinghamMixture out;
  for (auto _ : state) {
    reducer.reduce(input, 10, out);  // in place: no allocation after the first iteration
    benchmark::DoNotOptimize(out.weights().data());
  }
  const bmm::ReductionSummary& s = reducer.summary();
  state.counters["merges"] = static_cast<double>(s.merges);
  state.counters["costs"] = static_cast<double>(s.cost_evaluations);
  state.counters["bounds"] = static_cast<double>(s.bound_evaluations);
  state.counters["total_cost"] = s.total_cost;
  state.counters["removed"] = static_cast<double>(s.removed);
  state.SetLabel(std::string(reducer.name()) + " " + std::to_string(input.size()) + "->10");
}

// --- The M+R step's reduction (28-component view measurement x 10-component prior) ---------------

std::vector<Eigen::Vector3d> half_sphere_directions(int n) {  // as bench_filters: a Fibonacci lattice
  std::vector<Eigen::Vector3d> d;
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (i + 0.5) / n;
    const double r = std::sqrt(1 - z * z);
    d.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return d;
}

bmm::BinghamMixture view_measurement(const bmm::ViewClassificationModel& model, int which) {
  std::vector<double> p(28, 0.3 / 27);
  p[which] = 0.7;
  const double a = 0.3 * which;
  const bmm::Quaternion camera = bmm::Quaternion(std::cos(a), std::sin(a) * 0.6, std::sin(a) * 0.8, 0).normalized();
  return model.measurement_mixture(camera, p);
}

/// The product the M+R filter reduces in its 4th step (the prior from 3 steps from the uniform).
const bmm::BinghamMixture& mr_step_input() {
  static const bmm::BinghamMixture m = [] {
    bmm::ViewModelOptions vo;
    vo.directions = half_sphere_directions(28);
    const bmm::ViewClassificationModel model(vo);
    bmm::RunnallsReducer reducer;
    bmm::BinghamMixture prior(bmm::Bingham::uniform());
    for (int i = 0; i < 3; ++i) prior = reducer.reduce(product(prior, view_measurement(model, i)), 10);
    return product(prior, view_measurement(model, 3));
  }();
  return m;
}

/// The reference: Runnalls' greedy without lazy evaluation (every pair's exact cost in a table,
/// TBB-parallel; after a merge the n - 2 costs of the new component; each row's cheapest partner
/// kept, so the next pair is a scan of n rows). Written against the
/// public merge_cost / merge_components: the same costs, the same merges.
struct FullTableGreedy {
  std::vector<double> w, cost;
  std::vector<bmm::Bingham> c;
  std::vector<std::uint32_t> live, best;
  std::size_t n = 0, evaluations = 0, merges = 0;
  double total = 0;
  bmm::FitOptions fit = bmm::RunnallsOptions{}.fit;

  double& at(std::uint32_t s, std::uint32_t t) { return cost[static_cast<std::size_t>(s) * n + t]; }
  void rescan(std::uint32_t s) {
    std::uint32_t arg = s;
    double low = std::numeric_limits<double>::infinity();
    for (const std::uint32_t t : live)
      if (t != s && at(s, t) < low) low = at(s, t), arg = t;
    best[s] = arg;
  }
  void run(const bmm::BinghamMixture& m, std::size_t n_max) {
    n = m.size();
    w.assign(m.weights().begin(), m.weights().end());
    c.assign(m.components().begin(), m.components().end());
    live.resize(n);
    for (std::uint32_t s = 0; s < n; ++s) live[s] = s;
    best.assign(n, 0);
    cost.resize(n * n);
    evaluations = merges = 0;
    total = 0;
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, static_cast<std::uint32_t>(n), 1), [&](const auto& rows) {
      for (std::uint32_t s = rows.begin(); s != rows.end(); ++s)
        for (std::uint32_t t = s + 1; t < n; ++t) at(s, t) = at(t, s) = bmm::merge_cost(w[s], c[s], w[t], c[t], fit);
    });
    evaluations += n * (n - 1) / 2;
    for (const std::uint32_t s : live) rescan(s);
    while (live.size() > n_max) {
      std::uint32_t s_min = live.front();
      for (const std::uint32_t s : live)
        if (at(s, best[s]) < at(s_min, best[s_min])) s_min = s;
      const std::uint32_t a = std::min(s_min, best[s_min]), b = std::max(s_min, best[s_min]);
      total += at(a, b);
      c[a] = bmm::merge_components(w[a], c[a], w[b], c[b], fit);
      w[a] += w[b];
      live.erase(std::find(live.begin(), live.end(), b));
      ++merges;
      if (live.size() <= n_max) break;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, live.size(), 4), [&](const auto& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) {
          const std::uint32_t t = live[k];
          if (t != a) at(a, t) = at(t, a) = t < a ? bmm::merge_cost(w[t], c[t], w[a], c[a], fit) : bmm::merge_cost(w[a], c[a], w[t], c[t], fit);
        }
      });
      evaluations += live.size() - 1;
      for (const std::uint32_t t : live) {
        if (t == a) continue;
        if (best[t] == a || best[t] == b) {
          rescan(t);
        } else if (at(t, a) < at(t, best[t]) || (at(t, a) == at(t, best[t]) && a < best[t])) {
          best[t] = a;
        }
      }
      rescan(a);
    }
  }
};

/// The M+R step's reduction, 280 -> 10, default options (no component is negligible here).
void BM_MR_reduce_views28x10(benchmark::State& state) {
  bmm::RunnallsReducer r;
  reduce(state, r, mr_step_input());
}
/// The same with the reference full-table greedy.
void BM_MR_reduce_views28x10_full_table(benchmark::State& state) {
  const auto threads = static_cast<std::size_t>(state.range(0));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  FullTableGreedy g;
  for (auto _ : state) {
    g.run(mr_step_input(), 10);
    benchmark::DoNotOptimize(g.c.data());
  }
  state.counters["merges"] = static_cast<double>(g.merges);
  state.counters["costs"] = static_cast<double>(g.evaluations);
  state.counters["total_cost"] = g.total;
  state.SetLabel("full table 280->10");
}
BENCHMARK(BM_MR_reduce_views28x10)->ArgNames({"threads"})->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MR_reduce_views28x10_full_table)->ArgNames({"threads"})->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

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

/// The same draws as copy counts per particle (Resampler::offspring_counts: what the SMC filter
/// uses; systematic and stratified compute N(i) - N(i - 1) directly, no ancestor array).
void BM_OffspringCounts(benchmark::State& state) {
  const auto scheme = static_cast<bmm::ResamplingScheme>(state.range(0));
  const auto threads = static_cast<std::size_t>(state.range(1));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  bmm::Resampler resampler({.scheme = scheme});
  resampler.reserve(kParticles, kParticles);
  std::vector<std::uint32_t> counts(kParticles);
  std::uint64_t seed = 1;
  for (auto _ : state) {
    resampler.offspring_counts(log_weights(), seed++, 0, kParticles, counts);
    benchmark::DoNotOptimize(counts.data());
    benchmark::ClobberMemory();
  }
  std::size_t distinct = 0;
  for (const std::uint32_t c : counts) distinct += c > 0;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kParticles));
  state.counters["distinct"] = static_cast<double>(distinct);
  state.SetLabel(std::string(bmm::to_string(scheme)) + " counts threads=" + std::to_string(threads));
}
BENCHMARK(BM_OffspringCounts)
    ->ArgNames({"scheme", "threads"})
    ->ArgsProduct({{0, 2}, {1, 2}})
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
