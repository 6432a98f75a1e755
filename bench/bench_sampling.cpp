// Bingham sampling: Glover's MH vs the Kent-Ganeiber-Mardia exact sampler, 100k samples per call,
// on 1 and 2 threads (tbb::global_control caps the worker count for the whole benchmark run).
//
//   bench_sampling --benchmark_min_time=1 --benchmark_repetitions=3
//
// Arguments: method (0 = metropolis_hastings, 1 = exact), case (0 = K (-900, -480, -27),
// 1 = K (-10, -2, -1)), threads. Counters: samples/s and the acceptance rate.
#include "bmm/models/bingham.hpp"
#include "bmm/models/sampling.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/global_control.h>

#include <Eigen/QR>

#include <cstdint>

namespace {

constexpr std::size_t kSamples = 100000;

bmm::Bingham bench_bingham(int which) {
  Eigen::Matrix4d M;
  M << 0.3, -1.2, 0.5, 2.0, 1.1, 0.4, -0.7, 0.2, -0.6, 0.9, 1.3, -0.4, 0.8, 0.1, 0.2, 1.5;
  const Eigen::Matrix4d V = Eigen::HouseholderQR<Eigen::Matrix4d>(M).householderQ();
  return which == 0 ? bmm::Bingham(Eigen::Vector3d(-900, -480, -27), V)
                    : bmm::Bingham(Eigen::Vector3d(-10, -2, -1), V);
}

void BM_Sample(benchmark::State& state) {
  const auto method = state.range(0) == 0 ? bmm::SamplingMethod::metropolis_hastings
                                          : bmm::SamplingMethod::exact;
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
                 (state.range(1) == 0 ? " K=(-900,-480,-27)" : " K=(-10,-2,-1)") + " threads=" +
                 std::to_string(threads));
}

BENCHMARK(BM_Sample)
    ->ArgNames({"method", "case", "threads"})
    ->ArgsProduct({{0, 1}, {0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
