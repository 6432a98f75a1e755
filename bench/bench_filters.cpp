// One whole filter step, stage by stage: SMC with the 28-component view-classification model (the
// card's stress case) and M+R (28-component measurement x N_max = 10 prior), on 1 and 2 threads.
// Per-stage times are reported as counters from the filter's own StepSummary. The prediction of a
// moving object (predict(u, noise) between steps) on the same filters, for its cost beside a step.
#include "bmm/engine/filters.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/motion.hpp"

#include <benchmark/benchmark.h>

#include "view_scenes.hpp"

#include <cmath>
#include <vector>

namespace {

// A view measurement: camera looking at the object along -c, class probabilities peaked on view 0
// with some confusion spread over the others.
bmm::BinghamMixture view_measurement(const bmm::ViewClassificationModel& model, int views, int which) {
  std::vector<double> p(views, 0.3 / (views - 1));
  p[which] = 0.7;
  const double a = 0.3 * which;
  const bmm::Quaternion camera = bmm::Quaternion(std::cos(a), std::sin(a) * 0.6, std::sin(a) * 0.8, 0).normalized();
  return model.measurement_mixture(camera, p);
}

// The view-classification model over those 28 directions.
bmm::ViewClassificationModel view_model() {
  bmm::ViewModelOptions vo;
  vo.directions = bmm_bench::half_sphere_directions(28);
  return bmm::ViewClassificationModel(vo);
}

// Per-stage milliseconds, averaged over the benchmark's iterations.
struct StageTimes {
  double weighting = 0, resampling = 0, fit = 0, sampling = 0, product = 0, reduction = 0, components = 0;
  int threads = 0;
  void add(const bmm::StepSummary& s) {
    weighting += 1e3 * s.weighting_seconds;
    resampling += 1e3 * s.resampling_seconds;
    fit += 1e3 * s.fit_seconds;
    sampling += 1e3 * s.sampling_seconds;
    product += 1e3 * s.product_seconds;
    reduction += 1e3 * s.reduction_seconds;
    components += double(s.components);
    threads = s.threads_used;
  }
  void report(benchmark::State& state) const {
    const auto avg = benchmark::Counter::kAvgIterations;
    state.counters["weighting_ms"] = benchmark::Counter(weighting, avg);
    state.counters["resampling_ms"] = benchmark::Counter(resampling, avg);
    state.counters["fit_ms"] = benchmark::Counter(fit, avg);
    state.counters["sampling_ms"] = benchmark::Counter(sampling, avg);
    state.counters["product_ms"] = benchmark::Counter(product, avg);
    state.counters["reduction_ms"] = benchmark::Counter(reduction, avg);
    state.counters["components"] = benchmark::Counter(components, avg);
    state.counters["threads"] = threads;
  }
};

void BM_smc_step_views28(benchmark::State& state) {
  const bmm::ViewClassificationModel model = view_model();
  bmm::SmcOptions o;
  o.particles = static_cast<std::size_t>(state.range(0));
  o.threads = static_cast<int>(state.range(1));
  bmm::SmcFilter filter(o);
  int k = 0;
  StageTimes times;
  for (auto _ : state) {
    const bmm::BinghamMixture z = view_measurement(model, 28, k++ % 28);
    times.add(filter.step(z));
  }
  times.report(state);
}
// Scaling: particle counts 10k, 100k, 1M (time should grow linearly) on 1 and 2 threads.
BENCHMARK(BM_smc_step_views28)
    ->ArgNames({"particles", "threads"})
    ->ArgsProduct({{10000, 100000, 1000000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_mr_step_views28_nmax10(benchmark::State& state) {
  const bmm::ViewClassificationModel model = view_model();
  bmm::MultiplyReduceOptions o;
  o.n_max = 10;
  o.threads = static_cast<int>(state.range(0));
  bmm::MultiplyReduceFilter filter(o);
  // Fill the prior to N_max components first.
  for (int i = 0; i < 3; ++i) filter.step(view_measurement(model, 28, i));
  int k = 3;
  StageTimes times;
  for (auto _ : state) times.add(filter.step(view_measurement(model, 28, k++ % 28)));
  times.report(state);
}
BENCHMARK(BM_mr_step_views28_nmax10)->ArgNames({"threads"})->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// A known rotation of ~6 degrees and isotropic process noise (kp = -2000: ~1 degree).
const bmm::Quaternion kMotion = bmm::Quaternion(0.9986, 0.0300, 0.0400, 0.0).normalized();

void BM_smc_predict(benchmark::State& state) {
  const bmm::ViewClassificationModel model = view_model();
  bmm::SmcOptions o;
  o.particles = static_cast<std::size_t>(state.range(0));
  o.threads = static_cast<int>(state.range(1));
  bmm::SmcFilter filter(o);
  for (int i = 0; i < 3; ++i) filter.step(view_measurement(model, 28, i));
  const bmm::Bingham noise = bmm::gaussian_noise(-2000);
  for (auto _ : state) filter.predict(kMotion, noise);
  state.counters["components"] = double(filter.posterior().size());
}
BENCHMARK(BM_smc_predict)
    ->ArgNames({"particles", "threads"})
    ->ArgsProduct({{100000, 1000000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_mr_predict_nmax10(benchmark::State& state) {
  const bmm::ViewClassificationModel model = view_model();
  bmm::MultiplyReduceOptions o;
  o.n_max = 10;
  bmm::MultiplyReduceFilter filter(o);
  for (int i = 0; i < 3; ++i) filter.step(view_measurement(model, 28, i));
  const bmm::Bingham noise = bmm::gaussian_noise(-2000);
  for (auto _ : state) filter.predict(kMotion, noise);
  state.counters["components"] = double(filter.posterior().size());
}
BENCHMARK(BM_mr_predict_nmax10)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
