// Bingham mixtures: the batch log-density (SIMD float, SIMD double, scalar double reference) of 100k
// quaternions under the 28-component view-classification-like mixture, on 1 and 2 threads
// (tbb::global_control caps the worker count); MAP extraction with 50k samples; the product of a
// 28- and a 10-component mixture (paper eq. 13).
//
//   bench_mixture --benchmark_min_time=0.5 --benchmark_repetitions=5
#include "bmm/kernels/mixture_kernel.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_product.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/global_control.h>

#include <Eigen/QR>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

namespace {

constexpr std::size_t kParticles = 100000;

Eigen::Matrix4d random_basis(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i) = g(rng);
  return Eigen::HouseholderQR<Eigen::Matrix4d>(m).householderQ();
}

/// 28 great circles, K = (-27, -27, 0) (the paper's bunny view model, III-B), random bases and
/// random weights.
bmm::BinghamMixture view_model(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.1, 1);
  std::vector<double> w;
  std::vector<bmm::Bingham> c;
  for (int i = 0; i < 28; ++i) {
    w.push_back(u(rng));
    c.emplace_back(Eigen::Vector3d(-27, -27, 0), random_basis(rng));
  }
  return bmm::BinghamMixture::from_unnormalized(w, c);
}

/// A 10-component posterior-like prior: peaked Binghams (K = (-240, -240, -240) to (-60, -60, -60))
/// and a uniform component.
bmm::BinghamMixture prior_model(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.1, 1);
  std::vector<double> w;
  std::vector<bmm::Bingham> c;
  for (int i = 0; i < 9; ++i) {
    const double k = -60.0 * (1 + i % 4);
    w.push_back(u(rng));
    c.emplace_back(Eigen::Vector3d(k, k, k), random_basis(rng));
  }
  w.push_back(0.05);
  c.push_back(bmm::Bingham::uniform());
  return bmm::BinghamMixture::from_unnormalized(w, c);
}

template <class T>
bmm::QuaternionArray<T> random_quaternions(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  bmm::QuaternionArray<T> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector4d v(g(rng), g(rng), g(rng), g(rng));
    v.normalize();
    q.set(i, {T(v[0]), T(v[1]), T(v[2]), T(v[3])});
  }
  return q;
}

template <class T>
void BM_mixture_log_density_simd(benchmark::State& state) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(state.range(0)));
  const bmm::BinghamMixture m = view_model(1);
  const bmm::QuaternionArray<T> q = random_quaternions<T>(kParticles, 2);
  std::vector<T> out(kParticles);
  for (auto _ : state) {
    m.log_density(q.view(), std::span<T>(out));
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kParticles));
}
BENCHMARK_TEMPLATE(BM_mixture_log_density_simd, float)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_TEMPLATE(BM_mixture_log_density_simd, double)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

/// The scalar double reference (mixture_log_density_reference: full 4 x 4 sum, two-pass std::exp
/// log-sum-exp), one thread: what one core does without SIMD.
void BM_mixture_log_density_reference(benchmark::State& state) {
  const bmm::BinghamMixture m = view_model(1);
  std::vector<bmm::MixtureReferenceComponent> comps;
  for (std::size_t i = 0; i < m.size(); ++i)
    comps.push_back({m.log_weights()[i], m.component(i).parameter_matrix(), m.component(i).log_normalizer()});
  const bmm::QuaternionArray<double> q = random_quaternions<double>(kParticles, 2);
  std::vector<double> out(kParticles);
  for (auto _ : state) {
    bmm::mixture_log_density_reference<double>(comps, q.view(), out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kParticles));
}
BENCHMARK(BM_mixture_log_density_reference)->Unit(benchmark::kMicrosecond)->UseRealTime();

/// MAP extraction (sample 50k from the mixture, evaluate, keep the best, refine) on a posterior-like
/// 10-component mixture (peaked components, K = -60 .. -240) and on the 28-component view model.
/// Arguments: model (0 = posterior-like, 1 = view model), refine (0/1), threads, sampler (0 = exact,
/// 1 = metropolis_hastings), samples (thousands; the paper's 50 by default).
void BM_map_estimate(benchmark::State& state) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(state.range(2)));
  const bmm::BinghamMixture m = state.range(0) == 0 ? prior_model(3) : view_model(1);
  bmm::MapOptions options;
  options.refine = state.range(1) != 0;
  options.sampling.method = state.range(3) == 0 ? bmm::SamplingMethod::exact : bmm::SamplingMethod::metropolis_hastings;
  options.samples = static_cast<std::size_t>(state.range(4)) * 1000;
  bmm::MapEstimator estimator(options);
  std::uint64_t seed = 1;
  int iterations = 0;
  for (auto _ : state) {
    const bmm::MapEstimate e = estimator.estimate(m, seed++);
    iterations += e.refine_iterations;
    benchmark::DoNotOptimize(e);
  }
  state.counters["refine_iterations"] = static_cast<double>(iterations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_map_estimate)
    ->ArgNames({"model", "refine", "threads", "mh", "ksamples"})
    ->Args({0, 0, 1, 0, 50})->Args({0, 1, 1, 0, 50})->Args({0, 1, 2, 0, 50})->Args({0, 1, 1, 1, 50})
    ->Args({0, 1, 2, 1, 50})->Args({1, 1, 1, 0, 50})->Args({1, 1, 2, 0, 50})
    ->Args({0, 1, 2, 1, 5})->Args({1, 1, 2, 1, 5})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();

/// MAP stages on their own, posterior-like model, 50k samples: 0 = mixture sampling (exact),
/// 1 = mixture sampling (MH), 2 = SIMD double log-density, 3 = refinement from the best sample.
/// Arguments: stage, threads.
void BM_map_stage(benchmark::State& state) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(state.range(1)));
  const bmm::BinghamMixture m = prior_model(3);
  constexpr std::size_t n = 50000;
  bmm::QuaternionArray<double> s(n);
  std::vector<std::size_t> counts(m.size());
  std::vector<double> ld(n);
  bmm::MixtureSamplingOptions options;
  bmm::sample(m, 1, s.mutable_view(), counts, options);
  m.log_density(s.view(), std::span<double>(ld));
  const bmm::Quaternion best = s[static_cast<std::size_t>(std::max_element(ld.begin(), ld.end()) - ld.begin())];
  if (state.range(0) == 1) options.method = bmm::SamplingMethod::metropolis_hastings;
  std::uint64_t seed = 2;
  for (auto _ : state) {
    switch (state.range(0)) {
      case 0:
      case 1: bmm::sample(m, seed++, s.mutable_view(), counts, options); break;
      case 2: m.log_density(s.view(), std::span<double>(ld)); break;
      default: benchmark::DoNotOptimize(bmm::refine_mode(m, best));
    }
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_map_stage)
    ->ArgNames({"stage", "threads"})
    ->Args({0, 1})->Args({0, 2})->Args({1, 1})->Args({1, 2})->Args({2, 1})->Args({2, 2})->Args({3, 1})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();

/// Product of the 28-component view model and the 10-component prior (280 Bingham products, each
/// an eigendecomposition and a normalizer), exact weights; argument: threads.
void BM_mixture_product(benchmark::State& state) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(state.range(0)));
  const bmm::BinghamMixture a = view_model(1), b = prior_model(3);
  for (auto _ : state) benchmark::DoNotOptimize(bmm::multiply(a, b));
}
BENCHMARK(BM_mixture_product)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
