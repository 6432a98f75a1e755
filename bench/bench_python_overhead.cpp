// The C++ side of the Python package's overhead benchmark (tools/python/bench/overhead.py runs this
// program and the same calls through `bmm`, in one run, and prints the ratio): the calls a Python
// user makes for 100k log-densities, 100k samples and an SMC step, made here on data already in the
// library's structure-of-arrays form.
#include "bmm/engine/filters.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include "view_scenes.hpp"

#include <cmath>
#include <span>
#include <vector>

namespace {

constexpr std::size_t kRows = 100000;

// The Bingham of the Python benchmark: K = (-40, -12, -3), V = I (mode the identity's column v4).
bmm::Bingham bench_bingham() { return bmm::Bingham(Eigen::Vector3d(-40, -12, -3), Eigen::Matrix4d::Identity()); }

void BM_python_baseline_log_density(benchmark::State& state) {
  const bmm::Bingham b = bench_bingham();
  bmm::QuaternionArray<double> q(kRows);
  bmm::sample(b, 1, q.mutable_view());
  std::vector<double> out(kRows);
  for (auto _ : state) {
    b.log_density(q.view(), out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRows));
}
BENCHMARK(BM_python_baseline_log_density)->Unit(benchmark::kMicrosecond)->UseRealTime();

// The same on both cores, split as the Python call splits its rows (TBB tasks of at least 4096).
void BM_python_baseline_log_density_parallel(benchmark::State& state) {
  const bmm::Bingham b = bench_bingham();
  bmm::QuaternionArray<double> q(kRows);
  bmm::sample(b, 1, q.mutable_view());
  std::vector<double> out(kRows);
  for (auto _ : state) {
    oneapi::tbb::parallel_for(oneapi::tbb::blocked_range<std::size_t>(0, kRows, 4096),
                              [&](const oneapi::tbb::blocked_range<std::size_t>& r) {
                                b.log_density(q.view().subspan(r.begin(), r.size()),
                                              std::span<double>(out).subspan(r.begin(), r.size()));
                              });
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRows));
}
BENCHMARK(BM_python_baseline_log_density_parallel)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_python_baseline_sample(benchmark::State& state) {
  const bmm::Bingham b = bench_bingham();
  bmm::QuaternionArray<double> q(kRows);
  std::uint64_t seed = 0;
  for (auto _ : state) {
    bmm::sample(b, seed++, q.mutable_view());
    benchmark::DoNotOptimize(q.mutable_view().w.data());
  }
}
BENCHMARK(BM_python_baseline_sample)->Unit(benchmark::kMicrosecond)->UseRealTime();

// bench_filters.cpp's SMC case: 28 directions on a Fibonacci half-sphere lattice, probabilities 0.7
// on view k and 0.3 spread over the others, camera (cos a, 0.6 sin a, 0.8 sin a, 0), a = 0.3 k.
void BM_python_baseline_smc_step(benchmark::State& state) {
  bmm::ViewModelOptions vo;
  vo.directions = bmm_bench::half_sphere_directions(28);
  const bmm::ViewClassificationModel model(vo);
  bmm::SmcOptions o;
  o.particles = kRows;
  bmm::SmcFilter filter(o);
  int k = 0;
  for (auto _ : state) {
    std::vector<double> p(28, 0.3 / 27);
    p[static_cast<std::size_t>(k)] = 0.7;
    const double a = 0.3 * k;
    const bmm::Quaternion camera =
        bmm::Quaternion(std::cos(a), std::sin(a) * 0.6, std::sin(a) * 0.8, 0).normalized();
    benchmark::DoNotOptimize(filter.step(model.measurement_mixture(camera, p)));
    k = (k + 1) % 28;
  }
}
BENCHMARK(BM_python_baseline_smc_step)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
