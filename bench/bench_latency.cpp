// Step latency for embedding: 1,000 consecutive SMC and M+R steps on a generated view-classification
// sequence (the 28-component model), on 1 and 2 threads. Reports the p50, p90, p99 and max step latency
// (wall clock per step, milliseconds) and the heap allocations per step after the first, counted by
// replacing the global operator new and the C allocation functions for this program. BM_memory_*:
// the heap memory a filter holds after construction and the most it holds while stepping.
//
//   bench/bench_latency [--benchmark_filter=latency_smc|latency_mr|startup|memory]    (BMM_LATENCY_STEPS=N: not 1,000)
#include "bmm/engine/filters.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include <sys/resource.h>

#include "counting_allocator.hpp"  // counts every operator new and malloc of this program
#include "view_scenes.hpp"

namespace {

std::size_t steps_from_environment() {
  const char* s = std::getenv("BMM_LATENCY_STEPS");
  const long n = s ? std::strtol(s, nullptr, 10) : 1000;
  return static_cast<std::size_t>(std::max(2L, n));
}

void run_sequence(benchmark::State& state, bmm::OrientationFilter& filter) {
  const std::size_t steps = steps_from_environment();
  const std::vector<bmm::BinghamMixture> z = bmm_bench::view_sequence(steps);
  std::vector<double> latency_ms(steps);
  long allocations_after_first = 0, allocations_before = 0;
  for (auto _ : state) {
    for (std::size_t t = 0; t < steps; ++t) {
      if (t == 1) allocations_before = g_allocations.load();
      const auto t0 = std::chrono::steady_clock::now();
      filter.step(z[t]);
      latency_ms[t] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    allocations_after_first = g_allocations.load() - allocations_before;
  }
  std::vector<double> sorted(latency_ms.begin() + 1, latency_ms.end());  // the first step is setup
  std::sort(sorted.begin(), sorted.end());
  const auto quantile = [&](double p) { return sorted[static_cast<std::size_t>(p * static_cast<double>(sorted.size() - 1))]; };
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["first_ms"] = latency_ms[0];
  state.counters["p50_ms"] = quantile(0.5);
  state.counters["p90_ms"] = quantile(0.9);
  state.counters["p99_ms"] = quantile(0.99);
  state.counters["max_ms"] = sorted.back();
  state.counters["slowest_step"] =
      static_cast<double>(std::max_element(latency_ms.begin() + 1, latency_ms.end()) - latency_ms.begin());
  state.counters["allocations_per_step"] = static_cast<double>(allocations_after_first) / static_cast<double>(steps - 1);
  state.counters["threads"] = filter.last_summary().threads_used;
}

void BM_latency_smc_views28(benchmark::State& state) {
  bmm::SmcOptions o;
  o.particles = 100000;
  o.threads = static_cast<int>(state.range(0));
  bmm::SmcFilter filter(o);
  run_sequence(state, filter);
}
BENCHMARK(BM_latency_smc_views28)->ArgNames({"threads"})->Arg(1)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

/// The process's minor page faults so far (first touches of fresh memory).
long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

// Start-up: constructing an SMC filter (100k particles) and a MapEstimator (50k samples, reserved
// for the view model's 28 components), the first step and the first MAP, against the median of the
// next seven steps and MAPs (the steady state); the minor page faults (first touches) of each.
void BM_startup_smc_views28(benchmark::State& state) {
  using clock = std::chrono::steady_clock;
  const auto ms = [](clock::time_point t0) { return std::chrono::duration<double, std::milli>(clock::now() - t0).count(); };
  const std::vector<bmm::BinghamMixture> z = bmm_bench::view_sequence(8);
  double construct = 0, first_step = 0, first_map = 0;
  long first_step_faults = 0, first_map_faults = 0, later_faults = 0;
  std::vector<double> steps, maps;
  for (auto _ : state) {
    auto t0 = clock::now();
    bmm::SmcOptions o;
    o.particles = 100000;
    o.threads = static_cast<int>(state.range(0));
    bmm::SmcFilter filter(o);
    bmm::MapEstimator map_estimator;
    map_estimator.reserve(28);  // the view model's components
    construct = ms(t0);
    for (std::size_t t = 0; t < z.size(); ++t) {
      long faults = minor_faults();
      t0 = clock::now();
      filter.step(z[t]);
      (t == 0 ? first_step : steps.emplace_back()) = ms(t0);
      (t == 0 ? first_step_faults : later_faults) += minor_faults() - faults;
      faults = minor_faults();
      t0 = clock::now();
      benchmark::DoNotOptimize(map_estimator.estimate(filter.posterior(), t));
      (t == 0 ? first_map : maps.emplace_back()) = ms(t0);
      (t == 0 ? first_map_faults : later_faults) += minor_faults() - faults;
    }
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  state.counters["construct_ms"] = construct;
  state.counters["first_step_ms"] = first_step;
  state.counters["steady_step_ms"] = median(steps);
  state.counters["first_map_ms"] = first_map;
  state.counters["steady_map_ms"] = median(maps);
  state.counters["first_step_page_faults"] = static_cast<double>(first_step_faults);
  state.counters["first_map_page_faults"] = static_cast<double>(first_map_faults);
  state.counters["later_page_faults"] = static_cast<double>(later_faults);  // the next seven steps and MAPs
}
BENCHMARK(BM_startup_smc_views28)->ArgNames({"threads"})->Arg(2)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_latency_mr_views28_nmax10(benchmark::State& state) {
  bmm::MultiplyReduceOptions o;
  o.n_max = 10;
  o.threads = static_cast<int>(state.range(0));
  bmm::MultiplyReduceFilter filter(o);
  run_sequence(state, filter);
}
BENCHMARK(BM_latency_mr_views28_nmax10)->ArgNames({"threads"})->Arg(1)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// Heap memory per filter: the bytes held after construction and the peak over construction and 28
// steps (one pass over the training views), above what the program held before; for the SMC filter
// also with a MapEstimator (50k samples, reserved) estimating after every step.
constexpr double kMB = 1e6;

void report_memory(benchmark::State& state, const HeapPeak& heap, long constructed) {
  const long peak = heap.peak(), held = heap.held();  // before the counters' own allocations
  state.counters["constructed_MB"] = static_cast<double>(constructed) / kMB;
  state.counters["peak_MB"] = static_cast<double>(peak) / kMB;
  state.counters["held_after_steps_MB"] = static_cast<double>(held) / kMB;
}

void BM_memory_smc_views28(benchmark::State& state) {
  const std::vector<bmm::BinghamMixture> z = bmm_bench::view_sequence(28);
  const bool with_map = state.range(1) != 0;
  for (auto _ : state) {
    const HeapPeak heap;
    bmm::SmcOptions o;
    o.particles = static_cast<std::size_t>(state.range(0));
    bmm::SmcFilter filter(o);
    bmm::MapEstimator map_estimator;
    if (with_map) map_estimator.reserve(28);
    const long constructed = heap.held();
    for (std::size_t t = 0; t < z.size(); ++t) {
      filter.step(z[t]);
      if (with_map) benchmark::DoNotOptimize(map_estimator.estimate(filter.posterior(), t));
    }
    report_memory(state, heap, constructed);
  }
}
BENCHMARK(BM_memory_smc_views28)
    ->ArgNames({"particles", "map"})
    ->Args({10000, 0})
    ->Args({100000, 0})
    ->Args({100000, 1})
    ->Args({1000000, 0})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_memory_mr_views28(benchmark::State& state) {
  const std::vector<bmm::BinghamMixture> z = bmm_bench::view_sequence(28);
  for (auto _ : state) {
    const HeapPeak heap;
    bmm::MultiplyReduceOptions o;
    o.n_max = static_cast<std::size_t>(state.range(0));
    o.measurement_capacity = static_cast<std::size_t>(state.range(1));
    bmm::MultiplyReduceFilter filter(o);
    const long constructed = heap.held();
    for (const bmm::BinghamMixture& m : z) filter.step(m);
    report_memory(state, heap, constructed);
  }
}
BENCHMARK(BM_memory_mr_views28)
    ->ArgNames({"n_max", "capacity"})
    ->Args({10, 0})
    ->Args({10, 28})
    ->Args({50, 28})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
