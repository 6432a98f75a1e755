// Stress: many consecutive SMC and M+R steps with the 28-component view-classification model on
// generated data (one object, a long sequence of views). Every step: no NaN, weights normalized,
// component counts bounded; memory flat (resident set at step 100 vs at the end); the same posterior
// for the same seed on 1 and 2 threads.
//
// CI runs the short version (1,000 steps, 20k particles; 300 under ASan). The long one, as docs/RELIABILITY.md says:
//   BMM_STRESS_STEPS=10000 BMM_STRESS_PARTICLES=100000 build/release/tests/test_stress
#include "bmm/engine/filters.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/experiments/synthetic.hpp"
#include "skip.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

using namespace bmm;

namespace {

std::size_t from_environment(const char* name, std::size_t fallback) {
  const char* s = std::getenv(name);
  if (!s) return fallback;
  const long v = std::strtol(s, nullptr, 10);
  return v > 0 ? static_cast<std::size_t>(v) : fallback;
}

/// Resident set size of this process now (VmRSS of /proc/self/status), in MiB: unlike the
/// process-wide peak (getrusage's ru_maxrss), it can show each run's own growth.
double rss_mib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  return 0;
}

struct Run {
  BinghamMixture posterior;
  double rss_at_100 = 0, rss_at_end = 0;
  double final_map_error_deg = 0;
};

/// Runs `filter` over the sequence, checking every step.
Run run(OrientationFilter& filter, std::size_t max_components, const ViewClassificationModel& model,
        const SyntheticViewSequence& seq) {
  Run r;
  BinghamMixture z;
  const std::size_t D = model.direction_count();
  const Eigen::Vector4d truth = seq.truth.wxyz();
  std::size_t bad_steps = 0;
  for (std::size_t t = 0; t < seq.size(); ++t) {
    model.measurement_mixture(seq.cameras[t], std::span<const double>(seq.probabilities.data() + t * D, D), z);
    const StepSummary& s = filter.step(z);
    const BinghamMixture& p = filter.posterior();
    double sum = 0;
    bool finite = std::isfinite(s.seconds) && p.size() >= 1 && p.size() <= max_components;
    for (std::size_t i = 0; i < p.size(); ++i) {
      sum += p.weight(i);
      finite = finite && std::isfinite(p.weight(i)) && p.component(i).kappa().allFinite() &&
               std::isfinite(p.component(i).log_normalizer());
    }
    finite = finite && std::abs(sum - 1) < 1e-12 && std::isfinite(p.log_density(truth));
    if (!finite) {
      ++bad_steps;
      if (bad_steps <= 3) {  // name the first few
        CAPTURE(t);
        CAPTURE(p.size());
        CAPTURE(sum);
        CHECK(finite);
      }
    }
    if (t + 1 == 100) r.rss_at_100 = rss_mib();
  }
  CHECK(bad_steps == 0);
  r.rss_at_end = rss_mib();
  r.posterior = filter.posterior();
  MapEstimator map;
  r.final_map_error_deg = angular_distance_deg(map.estimate(r.posterior, 1).mode, seq.truth);
  return r;
}

void check_same(const BinghamMixture& a, const BinghamMixture& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a.weight(i) == b.weight(i));
    CHECK(a.component(i).kappa() == b.component(i).kappa());
    CHECK(a.component(i).basis() == b.component(i).basis());
  }
}

}  // namespace

TEST_CASE("stress: long SMC and M+R runs with the 28-component view model stay finite, bounded, flat and deterministic") {
  if (rss_mib() <= 0) BMM_SKIP("no VmRSS in /proc/self/status to check that memory stays flat");
  const std::size_t steps = from_environment("BMM_STRESS_STEPS", 1000);
  const std::size_t particles = from_environment("BMM_STRESS_PARTICLES", 20000);
  ViewExperimentOptions vo = paper_view_options(ViewObject::bunny);
  vo.sequences = 1;
  vo.views = steps;
  vo.seed = 2026;
  const ViewExperiment data = generate_view_experiment(vo);
  const SyntheticViewSequence& seq = data.sequences.at(0);
  REQUIRE(seq.size() == steps);
  ViewModelOptions mo;
  mo.directions = data.training_directions;
  mo.view_kappa = -27;  // the paper's bunny
  const ViewClassificationModel model(mo);
  REQUIRE(model.direction_count() == 28);

  const auto smc = [&](int threads) {
    SmcOptions o;
    o.particles = particles;
    o.threads = threads;
    o.seed = 5;
    SmcFilter f(o);
    return run(f, max_fitted_components(o.fit), model, seq);
  };
  const auto mr = [&](int threads) {
    MultiplyReduceOptions o;
    o.n_max = 10;
    o.threads = threads;
    MultiplyReduceFilter f(o);
    return run(f, o.n_max, model, seq);
  };
  for (const bool is_smc : {true, false}) {
    CAPTURE(is_smc);
    const Run one = is_smc ? smc(1) : mr(1);
    const Run two = is_smc ? smc(2) : mr(2);
    check_same(one.posterior, two.posterior);
    MESSAGE((is_smc ? "SMC" : "M+R") << ", " << steps << " steps: RSS " << one.rss_at_100 << " MiB at step 100, "
            << one.rss_at_end << " MiB at the end (2 threads: " << two.rss_at_100 << ", " << two.rss_at_end
            << "); final MAP error " << one.final_map_error_deg << " deg");
    // Memory flat: the step path allocates nothing after the first step (test_step_allocations), so the
    // resident set may only move by page-level noise; 1 MiB is a third of one particle array (100k x 8 B x 4).
    if (steps > 100) {
      CHECK(one.rss_at_end - one.rss_at_100 < 1.0);
      CHECK(two.rss_at_end - two.rss_at_100 < 1.0);
    }
    // Still tracking the object after all those views (view model, ~2.4 deg on 20-view bunny sequences).
    CHECK(one.final_map_error_deg < 10.0);
  }
}
