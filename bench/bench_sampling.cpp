// Bingham sampling: Glover's MH vs the Kent-Ganeiber-Mardia exact sampler, the library's SIMD
// multi-stream samplers (models/src/sampling.cpp) against a plain scalar double reference written
// here (scalar pcg64 per block, Marsaglia-polar normals, one MH chain per block), on 1 and 2
// threads (tbb::global_control caps the worker count).
//
//   bench_sampling --benchmark_min_time=0.5 --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//
// BM_Sample: the library, 100k samples per call. Arguments: method (0 = metropolis_hastings,
//   1 = exact), case (0 = K (-900, -480, -27), 1 = K (-10, -2, -1)), threads.
// BM_SampleVsScalar: each iteration runs the library sampler and then the scalar reference on the
//   same input (same load conditions); the reported time is the library's (manual timing), the
//   counters give the scalar time and the ratio library / scalar from the same iterations.
//   Arguments: method, case, threads, n (10k, 100k, 1M).
// BM_MixtureSample: 100k samples from a mixture of 1, 10 or 28 components, all with
//   K = (-900, -480, -27) (exact sampler): many small components must not be slower than one.
#include "bmm/models/bingham.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_sampling.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"

#include "random_stream.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/QR>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace {

constexpr std::size_t kSamples = 100000;

Eigen::Matrix4d bench_basis() {
  Eigen::Matrix4d M;
  M << 0.3, -1.2, 0.5, 2.0, 1.1, 0.4, -0.7, 0.2, -0.6, 0.9, 1.3, -0.4, 0.8, 0.1, 0.2, 1.5;
  return Eigen::HouseholderQR<Eigen::Matrix4d>(M).householderQ();
}

bmm::Bingham bench_bingham(int which) {
  return which == 0 ? bmm::Bingham(Eigen::Vector3d(-900, -480, -27), bench_basis())
                    : bmm::Bingham(Eigen::Vector3d(-10, -2, -1), bench_basis());
}

const char* case_label(int which) { return which == 0 ? " K=(-900,-480,-27)" : " K=(-10,-2,-1)"; }

// --- The scalar double reference (the same samplers, one scalar stream per block) ---------------
//
// Block b of block_size samples uses pcg64 stream b (RandomStream: uniform = top 53 bits,
// Marsaglia-polar normals). MH: one chain per block, proposal y = sqrt(m) z, z ~ N(0, I), accepted
// with exp(w' - w), w = sum k c^2 + 2 log(|z|^2 / |y|^2). Exact: y_i ~ N(0, 1 / (1 + 2 lambda_i / b)),
// accepted if log U < -t + (4 - b)/2 + 2 log((b + 2t)/4). TBB-parallel over blocks like the library.
namespace scalar {

struct Counts {
  std::uint64_t proposals = 0, accepted = 0;
};

double envelope_parameter(const std::array<double, 4>& lambda) {
  if (std::all_of(lambda.begin(), lambda.end(), [](double l) { return l == 0.0; })) return 4.0;
  double lo = 1.0, hi = 4.0, b = 1.0;
  for (int iteration = 0; iteration < 200; ++iteration) {
    double h = -1.0, dh = 0.0;
    for (double l : lambda) {
      const double r = 1.0 / (b + 2.0 * l);
      h += r;
      dh -= r * r;
    }
    if (h > 0.0) lo = b; else hi = b;
    if (h == 0.0) break;
    double next = b - h / dh;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - b) <= 1e-15 * b) {
      b = next;
      break;
    }
    b = next;
  }
  return b;
}

void store(const Eigen::Matrix4d& V, const std::array<double, 4>& c, const bmm::MutableQuaternionSpan<double>& out,
           std::size_t i) {
  const Eigen::Vector4d q = V * Eigen::Vector4d(c[0], c[1], c[2], c[3]);
  out.w[i] = q[0];
  out.x[i] = q[1];
  out.y[i] = q[2];
  out.z[i] = q[3];
}

Counts metropolis_block(const bmm::Bingham& b, int burn_in, int thinning, bmm::RandomStream& rng,
                        const bmm::MutableQuaternionSpan<double>& out) {
  const Eigen::Matrix4d& V = b.basis();
  const std::array<double, 4> kappa = {b.kappa()[0], b.kappa()[1], b.kappa()[2], 0.0};
  std::array<double, 4> sqrt_m;
  for (int i = 0; i < 4; ++i) sqrt_m[i] = std::sqrt(b.moments()[i]);
  Counts counts;
  std::array<double, 4> c = {0.0, 0.0, 0.0, 1.0};
  double w_current = -2.0 * std::log(b.moments()[3]);
  const auto step = [&] {
    std::array<double, 4> y;
    double z2 = 0.0, y2 = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double z = rng.normal();
      y[i] = sqrt_m[i] * z;
      z2 += z * z;
      y2 += y[i] * y[i];
    }
    const double inv_norm = 1.0 / std::sqrt(y2);
    double log_bingham = 0.0;
    for (int i = 0; i < 4; ++i) {
      y[i] *= inv_norm;
      log_bingham += kappa[i] * y[i] * y[i];
    }
    const double w_proposal = log_bingham + 2.0 * std::log(z2 / y2);
    const double log_ratio = w_proposal - w_current;
    ++counts.proposals;
    if (log_ratio >= 0.0 || std::log(rng.uniform()) < log_ratio) {
      c = y;
      w_current = w_proposal;
      ++counts.accepted;
    }
  };
  for (int i = 0; i < burn_in; ++i) step();
  for (std::size_t n = 0; n < out.size(); ++n) {
    for (int t = 0; t < thinning; ++t) step();
    store(V, c, out, n);
  }
  return counts;
}

Counts exact_block(const bmm::Bingham& bingham, bmm::RandomStream& rng, const bmm::MutableQuaternionSpan<double>& out) {
  std::array<double, 4> lambda = {-bingham.kappa()[0], -bingham.kappa()[1], -bingham.kappa()[2], 0.0};
  const double b = envelope_parameter(lambda);
  std::array<double, 4> sd;
  for (int i = 0; i < 4; ++i) sd[i] = 1.0 / std::sqrt(1.0 + 2.0 * lambda[i] / b);
  const double log_bound_offset = 0.5 * (4.0 - b);
  Counts counts;
  for (std::size_t n = 0; n < out.size(); ++n) {
    std::array<double, 4> y;
    for (;;) {
      double y2 = 0.0, ly2 = 0.0;
      for (int i = 0; i < 4; ++i) {
        y[i] = sd[i] * rng.normal();
        const double yy = y[i] * y[i];
        y2 += yy;
        ly2 += lambda[i] * yy;
      }
      const double t = ly2 / y2;
      const double log_accept = -t + log_bound_offset + 2.0 * std::log((b + 2.0 * t) * 0.25);
      ++counts.proposals;
      if (std::log(rng.uniform()) < log_accept) {
        const double inv_norm = 1.0 / std::sqrt(y2);
        for (double& v : y) v *= inv_norm;
        break;
      }
    }
    ++counts.accepted;
    store(bingham.basis(), y, out, n);
  }
  return counts;
}

void sample(const bmm::Bingham& b, std::uint64_t seed, const bmm::MutableQuaternionSpan<double>& out,
            const bmm::SamplingOptions& o) {
  const std::size_t n = out.size();
  const std::size_t blocks = (n + o.block_size - 1) / o.block_size;
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t block) {
    const std::size_t begin = block * o.block_size;
    const auto slice = out.subspan(begin, std::min(o.block_size, n - begin));
    bmm::RandomStream rng(seed, o.first_stream + block);
    if (o.method == bmm::SamplingMethod::exact) {
      exact_block(b, rng, slice);
    } else {
      metropolis_block(b, o.burn_in, o.thinning, rng, slice);
    }
  });
}

}  // namespace scalar

bmm::SamplingMethod method_of(std::int64_t arg) {
  return arg == 0 ? bmm::SamplingMethod::metropolis_hastings : bmm::SamplingMethod::exact;
}

void BM_Sample(benchmark::State& state) {
  const auto method = method_of(state.range(0));
  const bmm::Bingham b = bench_bingham(static_cast<int>(state.range(1)));
  const auto threads = static_cast<std::size_t>(state.range(2));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  bmm::SamplingOptions options;
  options.method = method;  // defaults otherwise: burn_in 100, thinning 1, block_size 4096
  bmm::QuaternionArray<double> out(kSamples);
  std::uint64_t seed = 1;
  bmm::SamplingSummary summary;
  for (auto _ : state) {
    summary = bmm::sample(b, seed++, out.mutable_view(), options);
    benchmark::DoNotOptimize(out.w().data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kSamples));
  state.counters["acceptance"] = summary.acceptance_rate();
  state.SetLabel(std::string(method == bmm::SamplingMethod::exact ? "exact" : "MH") +
                 case_label(static_cast<int>(state.range(1))) + " threads=" + std::to_string(threads));
}

BENCHMARK(BM_Sample)
    ->ArgNames({"method", "case", "threads"})
    ->ArgsProduct({{0, 1}, {0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Isotropic process noise K = k (1, 1, 1), k = -2000 (a moving object's, ~1.6 deg): the dedicated
// sampler (sampler 1) against the general exact one (sampler 0) on the same Bingham.
void BM_SampleIsotropic(benchmark::State& state) {
  const bool dedicated = state.range(0) == 1;
  const auto threads = static_cast<std::size_t>(state.range(1));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  const bmm::Bingham b = bmm::gaussian_noise(-2000);
  bmm::QuaternionArray<double> out(kSamples);
  std::uint64_t seed = 1;
  bmm::SamplingSummary summary;
  for (auto _ : state) {
    summary = dedicated ? bmm::sample_isotropic(b, seed++, out.mutable_view()) : bmm::sample(b, seed++, out.mutable_view());
    benchmark::DoNotOptimize(out.w().data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kSamples));
  state.counters["acceptance"] = summary.acceptance_rate();
  state.SetLabel(std::string(dedicated ? "sample_isotropic" : "sample (exact)") + " threads=" + std::to_string(threads));
}
BENCHMARK(BM_SampleIsotropic)
    ->ArgNames({"sampler", "threads"})
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SampleVsScalar(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const auto method = method_of(state.range(0));
  const bmm::Bingham b = bench_bingham(static_cast<int>(state.range(1)));
  const auto threads = static_cast<std::size_t>(state.range(2));
  const auto n = static_cast<std::size_t>(state.range(3));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  bmm::SamplingOptions options;
  options.method = method;
  bmm::QuaternionArray<double> out(n), reference(n);
  std::uint64_t seed = 1;
  double simd_seconds = 0, scalar_seconds = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    bmm::sample(b, seed, out.mutable_view(), options);
    benchmark::DoNotOptimize(out.w().data());
    benchmark::ClobberMemory();
    const auto t1 = Clock::now();
    scalar::sample(b, seed, reference.mutable_view(), options);
    benchmark::DoNotOptimize(reference.w().data());
    benchmark::ClobberMemory();
    const auto t2 = Clock::now();
    ++seed;
    const double simd = std::chrono::duration<double>(t1 - t0).count();
    simd_seconds += simd;
    scalar_seconds += std::chrono::duration<double>(t2 - t1).count();
    state.SetIterationTime(simd);
  }
  const auto iterations = static_cast<double>(state.iterations());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["scalar_ms"] = 1e3 * scalar_seconds / iterations;
  state.counters["simd_ms"] = 1e3 * simd_seconds / iterations;
  state.counters["ratio"] = simd_seconds / scalar_seconds;  // library / scalar: < 1 is faster
  state.SetLabel(std::string(method == bmm::SamplingMethod::exact ? "exact" : "MH") +
                 case_label(static_cast<int>(state.range(1))) + " threads=" + std::to_string(threads));
}

BENCHMARK(BM_SampleVsScalar)
    ->ArgNames({"method", "case", "threads", "n"})
    ->ArgsProduct({{0, 1}, {0, 1}, {1, 2}, {10000, 100000, 1000000}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(0.1)  // of library time; the scalar runs' time comes on top
    ->UseManualTime();

/// `components` Binghams with K = (-900, -480, -27) (so only the component count differs from the
/// one-component case), random bases and weights (fixed seed).
bmm::BinghamMixture bench_mixture(int components) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0.1, 1);
  std::vector<double> w;
  std::vector<bmm::Bingham> c;
  for (int i = 0; i < components; ++i) {
    Eigen::Matrix4d m;
    for (int j = 0; j < 16; ++j) m(j) = g(rng);
    const Eigen::Matrix4d V = Eigen::HouseholderQR<Eigen::Matrix4d>(m).householderQ();
    w.push_back(u(rng));
    c.emplace_back(Eigen::Vector3d(-900, -480, -27), V);
  }
  return bmm::BinghamMixture::from_unnormalized(w, c);
}

void BM_MixtureSample(benchmark::State& state) {
  const auto components = static_cast<int>(state.range(0));
  const auto threads = static_cast<std::size_t>(state.range(1));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  const bmm::BinghamMixture m = bench_mixture(components);
  bmm::QuaternionArray<double> out(kSamples);
  std::vector<std::size_t> counts(m.size());
  std::uint64_t seed = 1;
  bmm::MixtureSamplingSummary summary;
  for (auto _ : state) {
    summary = bmm::sample(m, seed++, out.mutable_view(), counts, bmm::MixtureSamplingOptions{});
    benchmark::DoNotOptimize(out.w().data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kSamples));
  state.counters["acceptance"] = summary.acceptance_rate();
  state.SetLabel("exact, " + std::to_string(components) + " components threads=" + std::to_string(threads));
}

BENCHMARK(BM_MixtureSample)
    ->ArgNames({"components", "threads"})
    ->ArgsProduct({{1, 10, 28}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
