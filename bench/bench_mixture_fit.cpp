// Mixture fitting of 100k posterior-like samples (engine/mixture_fit.hpp): Glover's greedy sample
// consensus and EM (started from it), on 1 and 2 threads (tbb::global_control caps the workers).
//
//   bench_mixture_fit --benchmark_min_time=1 --benchmark_repetitions=5
//
// Arguments: fitter (0 = sample_consensus, 1 = em), set (0 = one component K = (-900, -480, -27),
// 1 = the 4-fold symmetric posterior of paper III-A: K = -120 isotropic at rotations by 0, 90, 180,
// 270 deg about the object's z axis, weights 0.4/0.3/0.2/0.1, 2% uniform), threads. Counters: the
// components found, rounds (consensus) or E-steps (EM), and the uniform weight.
//
// BM_Stage times the pieces the fits are made of, single thread: the SIMD Bingham log-density over
// the 100k samples (one classification pass of the consensus, one component of an E-step), and the
// exact ML fit of a scatter matrix (a 16-sample candidate; a whole component).
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/engine/resampling.hpp"
#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/models/fit.hpp"
#include "bmm/models/sampling.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/global_control.h>

#include <Eigen/QR>

#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace {

constexpr std::size_t kSamples = 100000;

Eigen::Matrix4d basis_with_mode(const bmm::Quaternion& q) {
  const bmm::Quaternion e[4] = {{0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}, {1, 0, 0, 0}};
  Eigen::Matrix4d V;
  for (int i = 0; i < 4; ++i) V.col(i) = (q * e[i]).wxyz();
  return V;
}

bmm::QuaternionArray<double> make_set(int which) {
  Eigen::Matrix4d M;
  M << 0.3, -1.2, 0.5, 2.0, 1.1, 0.4, -0.7, 0.2, -0.6, 0.9, 1.3, -0.4, 0.8, 0.1, 0.2, 1.5;
  const Eigen::Matrix4d V = Eigen::HouseholderQR<Eigen::Matrix4d>(M).householderQ();
  if (which == 0) return bmm::sample(bmm::Bingham({-900, -480, -27}, V), kSamples, 1);
  const bmm::Quaternion base = bmm::Quaternion::from_wxyz(V.col(3));
  const double w[5] = {0.4 * 0.98, 0.3 * 0.98, 0.2 * 0.98, 0.1 * 0.98, 0.02};
  bmm::QuaternionArray<double> out(kSamples);
  std::size_t offset = 0;
  for (int c = 0; c < 5; ++c) {
    const std::size_t n = c < 4 ? static_cast<std::size_t>(w[c] * kSamples) : kSamples - offset;
    const double a = c * std::numbers::pi / 4;  // half of c * 90 deg about z
    const bmm::Bingham b = c < 4 ? bmm::Bingham({-120, -120, -120}, basis_with_mode(base * bmm::Quaternion(std::cos(a), 0, 0, std::sin(a))))
                                 : bmm::Bingham::uniform();
    bmm::SamplingOptions o;
    o.first_stream = static_cast<std::uint64_t>(c) << 32;
    const bmm::QuaternionArray<double> s = bmm::sample(b, n, 2, o);
    for (std::size_t i = 0; i < n; ++i) out.set(offset++, s[i]);
  }
  return out;
}

const bmm::QuaternionArray<double>& set(int which) {
  static const bmm::QuaternionArray<double> sets[2] = {make_set(0), make_set(1)};
  return sets[which];
}

void BM_Fit(benchmark::State& state) {
  const auto fitter_kind = state.range(0);
  const auto& samples = set(static_cast<int>(state.range(1)));
  const auto threads = static_cast<std::size_t>(state.range(2));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  bmm::MixtureFitOptions options;
  options.method = fitter_kind == 0 ? bmm::MixtureFitMethod::sample_consensus : bmm::MixtureFitMethod::em;
  const std::unique_ptr<bmm::MixtureFitter> fitter = bmm::make_mixture_fitter(options);
  fitter->reserve(kSamples);  // the buffers' page faults are a one-off, not part of a fit
  std::uint64_t seed = 1;
  for (auto _ : state) {
    bmm::BinghamMixture m = fitter->fit(samples, seed++);
    benchmark::DoNotOptimize(m);
  }
  const bmm::MixtureFitSummary& s = fitter->summary();
  state.counters["components"] = static_cast<double>(s.components);
  state.counters["iterations"] = s.iterations;
  state.counters["uniform"] = s.uniform_weight;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kSamples));
  state.SetLabel(std::string(fitter->name()) + (state.range(1) == 0 ? " 1 component" : " 4-fold + 2% uniform") +
                 " threads=" + std::to_string(threads));
}
BENCHMARK(BM_Fit)
    ->ArgNames({"fitter", "set", "threads"})
    ->ArgsProduct({{0, 1}, {0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

/// The SMC filter's input: set 1 after weighting by log-weights ~ N(0, 1.5^2) and systematic
/// resampling (~50% of the particles without offspring), given as the resampler leaves it (100k
/// samples, copies adjacent: the fitter merges them) or as the filter passes it (the distinct
/// ancestors weighted by their copy counts). Both are the same sample set, hence the same fit.
struct Resampled {
  bmm::QuaternionArray<double> copies, distinct;
  std::vector<double> multiplicity;
};
const Resampled& resampled() {
  static const Resampled r = [] {
    const bmm::QuaternionArray<double>& s = set(1);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> normal(0.0, 1.5);
    std::vector<double> l(kSamples);
    for (double& x : l) x = normal(rng);
    std::vector<std::uint32_t> counts(kSamples);
    bmm::Resampler().offspring_counts(l, 1, 0, kSamples, counts);
    Resampled out;
    for (std::size_t i = 0; i < kSamples; ++i) {
      for (std::uint32_t c = 0; c < counts[i]; ++c) out.copies.push_back(s[i]);
      if (counts[i] > 0) {
        out.distinct.push_back(s[i]);
        out.multiplicity.push_back(counts[i]);
      }
    }
    return out;
  }();
  return r;
}

void BM_FitResampled(benchmark::State& state) {
  const bool distinct = state.range(0) == 1;
  const auto threads = static_cast<std::size_t>(state.range(1));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  const Resampled& r = resampled();
  bmm::SampleConsensusFitter fitter;
  fitter.reserve(kSamples, true);
  bmm::BinghamMixture m;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    if (distinct) fitter.fit(r.distinct, r.multiplicity, seed++, m);
    else fitter.fit(r.copies, {}, seed++, m);
    benchmark::DoNotOptimize(m.weights().data());
  }
  state.counters["components"] = static_cast<double>(fitter.summary().components);
  state.counters["distinct"] = static_cast<double>(fitter.summary().distinct_samples);
  state.SetLabel(std::string(distinct ? "distinct ancestors + counts" : "resampled copies") + " threads=" +
                 std::to_string(threads));
}
BENCHMARK(BM_FitResampled)
    ->ArgNames({"distinct", "threads"})
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Stage(benchmark::State& state) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
  const auto& samples = set(1);
  const bmm::QuaternionSpan<double> q = samples.view();
  const bmm::Bingham b({-120, -120, -120}, Eigen::Matrix4d::Identity());
  const auto coef = bmm::QuadraticFormCoefficients<double>::from_parameter_matrix(b.parameter_matrix(), b.log_normalizer());
  std::vector<double> l(kSamples);
  switch (state.range(0)) {
    case 1:
      for (auto _ : state) {
        bmm::bingham_log_density<double>(coef, q, l);
        benchmark::DoNotOptimize(l.data());
      }
      state.SetLabel("Bingham log-density kernel 100k");
      break;
    case 2: {
      const Eigen::Matrix4d S = bmm::scatter_matrix(q.subspan(0, 16));
      for (auto _ : state) benchmark::DoNotOptimize(bmm::fit_bingham(S / S.trace()));
      state.SetLabel("fit_bingham(scatter) of a 16-sample subset");
      break;
    }
    case 3: {
      const Eigen::Matrix4d S = bmm::scatter_matrix(q.subspan(0, 40000));
      for (auto _ : state) benchmark::DoNotOptimize(bmm::fit_bingham(S / S.trace()));
      state.SetLabel("fit_bingham(scatter) of a component");
      break;
    }
  }
}
BENCHMARK(BM_Stage)->DenseRange(1, 3)->Unit(benchmark::kMicrosecond);

}  // namespace
