// The two fusion filters on generated data: M+R without reduction is exact Bayes, SMC agrees with it,
// both reach the paper's accuracy on a unique object, and M+R with p_S needs the exact product weights.
#include "bmm/engine/filters.hpp"

#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "bmm/experiments/synthetic.hpp"
#include "skip.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

using namespace bmm;

namespace {

// Measurements z_t = w_t o q o s_t (paper eq. 7, with a symmetry element s_t for flipped views),
// w_t ~ the p_G noise Bingham with concentration `noise_kappa`.
std::vector<Quaternion> generate(const Quaternion& q, double noise_kappa, const std::vector<Quaternion>& flips,
                                 std::uint64_t seed) {
  const QuaternionArray<double> w = sample(gaussian_noise(noise_kappa), flips.size(), seed);
  std::vector<Quaternion> z;
  for (std::size_t t = 0; t < flips.size(); ++t) z.push_back((w[t] * q * flips[t]).normalized());
  return z;
}

using test::random_rotation;

double map_error_deg(const BinghamMixture& posterior, const Quaternion& truth, std::uint64_t seed) {
  MapOptions o;
  o.samples = 20000;
  MapEstimator estimator(o);
  return angular_distance_deg(estimator.estimate(posterior, seed).mode, truth);
}

/// Steps `filter` through the measurements `views` of `truth` (p_G `model`); the MAP error after each.
std::vector<double> true_view_errors(SmcFilter& filter, const GaussianMeasurementModel& model,
                                     const std::vector<Quaternion>& views, const Quaternion& truth) {
  std::vector<double> errors;
  for (std::size_t t = 0; t < views.size(); ++t) {
    filter.step(model.measurement_mixture(views[t]));
    errors.push_back(map_error_deg(filter.posterior(), truth, 10 + t));
  }
  return errors;
}

/// The first view (0-based) from which on every error is below `tolerance_deg` (errors.size(): none).
std::size_t recovered_from(const std::vector<double>& errors, double tolerance_deg) {
  std::size_t recovered = errors.size();
  while (recovered > 0 && errors[recovered - 1] < tolerance_deg) --recovered;
  return recovered;
}

}  // namespace

TEST_CASE("M+R without reduction is exact Bayes: posterior = normalized product of the likelihoods") {
  std::mt19937_64 rng(12);
  const Quaternion q = random_rotation(rng);
  const std::vector<Quaternion> z = generate(q, -60, {Quaternion(), Quaternion(), Quaternion()}, 3);
  GaussianModelOptions go;
  go.kappa = -27;
  go.alpha = {0.9, 0.1};
  const GaussianMeasurementModel model(go);
  MultiplyReduceOptions o;
  o.n_max = 1000;  // never reduces: 2^3 components
  MultiplyReduceFilter filter(o);
  std::vector<BinghamMixture> likelihoods;
  for (const Quaternion& zt : z) {
    likelihoods.push_back(model.measurement_mixture(zt));
    filter.step(likelihoods.back());
  }
  CHECK(filter.posterior().size() == 8);
  // log posterior - sum_t log likelihood_t is the same constant everywhere ...
  double c0 = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector4d x = test::random_unit(rng);
    double sum = 0;
    for (const auto& l : likelihoods) sum += l.log_density(x);
    const double c = filter.posterior().log_density(x) - sum;
    if (i == 0) c0 = c;
    CHECK(c == doctest::Approx(c0).epsilon(1e-10));
  }
  // ... and the posterior integrates to one (direct integral over S^3).
  const double mass = test::integrate_sphere([&](const Eigen::Vector4d& x) { return std::exp(filter.posterior().log_density(x)); }, 128, 128);
  CHECK(std::abs(mass - 1) < 1e-8);
}

TEST_CASE("SMC agrees with exact M+R on a unimodal problem") {
  std::mt19937_64 rng(5);
  const Quaternion q = random_rotation(rng);
  const std::vector<Quaternion> z = generate(q, -240, std::vector<Quaternion>(4), 8);
  const GaussianMeasurementModel model;  // kappa -60, alpha (.95, .05)
  SmcOptions so;
  so.particles = 20000;
  so.seed = 1;
  SmcFilter smc(so);
  MultiplyReduceOptions mo;
  mo.n_max = 1000;
  MultiplyReduceFilter mr(mo);
  for (const Quaternion& zt : z) {
    const BinghamMixture l = model.measurement_mixture(zt);
    smc.step(l);
    mr.step(l);
  }
  // MAP estimates agree to within the Monte-Carlo spread of a 20k-particle posterior fit (the
  // posterior's angular std is ~ 19 deg / sqrt(4) ~ 5 deg; its mean is resolved to ~0.1 deg).
  MapOptions o;
  o.samples = 20000;
  MapEstimator estimator(o);
  const Quaternion a = estimator.estimate(smc.posterior(), 3).mode, b = estimator.estimate(mr.posterior(), 3).mode;
  CHECK(angular_distance_deg(a, b) < 1.0);
  // The posterior scatter matrices agree (its dominant eigenvalue and direction).
  Eigen::Matrix4d sa = Eigen::Matrix4d::Zero(), sb = Eigen::Matrix4d::Zero();
  for (std::size_t i = 0; i < smc.posterior().size(); ++i) sa += smc.posterior().weight(i) * smc.posterior().component(i).scatter();
  for (std::size_t i = 0; i < mr.posterior().size(); ++i) sb += mr.posterior().weight(i) * mr.posterior().component(i).scatter();
  CHECK((sa - sb).cwiseAbs().maxCoeff() < 0.01);
  CHECK(smc.last_summary().effective_sample_size > 1000);
}

TEST_CASE("a unique object with ~4 degree noise: MAP error over the last ten views well under 2 degrees") {
  std::mt19937_64 rng(77);
  const Quaternion q = random_rotation(rng);
  // noise kappa -1200: 68% of the rotation errors below ~4.4 degrees, as the paper's valve and control.
  const std::vector<Quaternion> z = generate(q, -1200, std::vector<Quaternion>(20), 21);
  const GaussianMeasurementModel model;  // Table II's best: kappa -60, alpha (.95, .05)
  MultiplyReduceOptions mo;
  mo.n_max = 1;
  MultiplyReduceFilter mr(mo);
  SmcOptions so;
  so.particles = 20000;
  SmcFilter smc(so);
  double mr_sum = 0, smc_sum = 0;
  for (std::size_t t = 0; t < z.size(); ++t) {
    const BinghamMixture l = model.measurement_mixture(z[t]);
    mr.step(l);
    smc.step(l);
    if (t >= 10) {
      mr_sum += map_error_deg(mr.posterior(), q, t);
      smc_sum += map_error_deg(smc.posterior(), q, t);
    }
    CHECK(mr.posterior().size() <= 1);
  }
  MESSAGE("avg MAP error over the last ten views: M+R " << mr_sum / 10 << " deg, SMC " << smc_sum / 10 << " deg");
  CHECK(mr_sum / 10 < 2.0);
  CHECK(smc_sum / 10 < 2.0);
}

TEST_CASE("M+R with p_S on a flipped sequence: exact product weights keep the truth, dropped ones do not") {
  std::mt19937_64 rng(4);
  const Quaternion q = random_rotation(rng);
  const std::vector<Quaternion> group = rotation_group(Eigen::Vector3d::UnitZ(), 4);  // 0, +90, -90, 180
  // 7 of 20 views flipped by +-90 or 180 degrees, 6 of them among the last ten (paper III-A, filter).
  std::vector<Quaternion> flips(20);
  flips[4] = group[1];
  flips[11] = group[2];
  flips[12] = group[3];
  flips[14] = group[1];
  flips[16] = group[3];
  flips[17] = group[2];
  flips[19] = group[1];
  const std::vector<Quaternion> z = generate(q, -900, flips, 9);
  SymmetricModelOptions so;
  so.kappa = -120;
  const SymmetricMeasurementModel model(so);
  double worst_exact = 0, worst_dropped = 0;
  MultiplyReduceOptions exact, dropped;
  exact.n_max = dropped.n_max = 5;
  dropped.exact_product_weights = false;
  MultiplyReduceFilter a(exact), b(dropped);
  for (std::size_t t = 0; t < z.size(); ++t) {
    const BinghamMixture l = model.measurement_mixture(z[t]);
    a.step(l);
    b.step(l);
    if (t >= 10) {
      worst_exact = std::max(worst_exact, map_error_deg(a.posterior(), q, t));
      worst_dropped = std::max(worst_dropped, map_error_deg(b.posterior(), q, t));
    }
  }
  MESSAGE("max MAP error over the last ten views: exact weights " << worst_exact << " deg, dropped " << worst_dropped << " deg");
  CHECK(worst_exact < 5.0);
  CHECK(worst_dropped > 45.0);
}

TEST_CASE("same seed, same SMC posterior on 1 and 2 threads") {
  if (test::allowed_threads() < 2) BMM_SKIP("this process may use only 1 thread: 2 threads would run as 1");
  const GaussianMeasurementModel model;
  const BinghamMixture l1 = model.measurement_mixture(Quaternion(0.5, 0.5, 0.5, 0.5));
  const BinghamMixture l2 = model.measurement_mixture(Quaternion(0.5, 0.5, 0.5, -0.5).normalized());
  auto run = [&](int threads) {
    SmcOptions o;
    o.particles = 10000;
    o.threads = threads;
    o.seed = 99;
    SmcFilter f(o);
    f.step(l1);
    f.step(l2);
    CHECK(f.last_summary().threads_used == threads);
    return f.posterior();
  };
  const BinghamMixture a = run(1), b = run(2);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a.weight(i) == b.weight(i));
    CHECK(a.component(i).kappa() == b.component(i).kappa());
    CHECK(a.component(i).basis() == b.component(i).basis());
  }
}

TEST_CASE("invalid filter options are rejected") {
  SmcOptions s;
  s.particles = 1;
  CHECK_THROWS_WITH_AS(SmcFilter{s}, doctest::Contains("particles"), std::invalid_argument);
  s = {};
  s.threads = -1;
  CHECK_THROWS_WITH_AS(SmcFilter{s}, doctest::Contains("threads"), std::invalid_argument);
  MultiplyReduceOptions m;
  m.n_max = 0;
  CHECK_THROWS_WITH_AS(MultiplyReduceFilter{m}, doctest::Contains("n_max"), std::invalid_argument);
  MultiplyReduceFilter f;
  CHECK_THROWS_AS(f.step(BinghamMixture{}), std::invalid_argument);
}

namespace {
/// Threads of this process now (Linux: the entries of /proc/self/task).
std::size_t process_threads() {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}
}  // namespace

TEST_CASE("a host arena: the filter runs in it, and nested filters add no threads beyond oneTBB's pool") {
  if (!std::filesystem::is_directory("/proc/self/task")) BMM_SKIP("no /proc/self/task to count the threads");
  const GaussianMeasurementModel model;
  const BinghamMixture l1 = model.measurement_mixture(Quaternion(0.5, 0.5, 0.5, 0.5));
  const BinghamMixture l2 = model.measurement_mixture(Quaternion(0.5, 0.5, 0.5, -0.5).normalized());
  auto run = [&](int threads, oneapi::tbb::task_arena* arena) {
    SmcOptions o;
    o.particles = 10000;
    o.threads = threads;
    o.arena = arena;
    o.seed = 99;
    SmcFilter f(o);
    f.step(l1);
    f.step(l2);
    return std::make_pair(f.posterior(), f.last_summary().threads_used);
  };
  oneapi::tbb::task_arena host(1);
  const auto [own, own_threads] = run(1, nullptr);
  const auto [hosted, hosted_threads] = run(2, &host);  // `threads` is ignored when an arena is given
  CHECK(own_threads == 1);
  CHECK(hosted_threads == 1);
  REQUIRE(own.size() == hosted.size());
  for (std::size_t i = 0; i < own.size(); ++i) CHECK(own.weight(i) == hosted.weight(i));

  // A host that already keeps oneTBB busy runs two all-core filters from its own parallel tasks: the
  // process never holds more threads than the main thread plus oneTBB's one worker pool
  // (default_concurrency - 1 workers), and each filter gives the result it gives alone.
  const std::size_t limit = 1 + static_cast<std::size_t>(oneapi::tbb::info::default_concurrency());
  std::vector<BinghamMixture> nested(2);
  std::atomic<std::size_t> most{0};
  oneapi::tbb::parallel_for(0, 2, [&](int k) {
    nested[static_cast<std::size_t>(k)] = run(0, nullptr).first;
    std::size_t now = process_threads(), seen = most.load();
    while (now > seen && !most.compare_exchange_weak(seen, now)) {}
  });
  CHECK(most.load() <= limit);
  const BinghamMixture alone = run(0, nullptr).first;
  for (const BinghamMixture& m : nested) {
    REQUIRE(m.size() == alone.size());
    for (std::size_t i = 0; i < m.size(); ++i) CHECK(m.weight(i) == alone.weight(i));
  }
}

TEST_CASE("float32 weighting costs no accuracy: its effect on MAP errors is below a change of seed") {
  // Five seeded p_G sequences (noise as the paper's valve: 68% of the errors below ~4.4 degrees),
  // 100k particles as in the paper. The float32 weights differ from the float64 ones by ~1e-4 nats,
  // which moves a few resampled ancestors and from there the Monte-Carlo path; a different seed moves
  // all of them. The precision's effect on the per-view MAP error must not exceed the seed's: at most
  // its size (full decorrelation) plus the noise of two 50-view means (~20% each), hence 1.5x.
  const GaussianMeasurementModel model;
  double sum32 = 0, sum64 = 0, precision_effect = 0, seed_effect = 0;
  for (std::uint64_t sequence = 0; sequence < 5; ++sequence) {
    std::mt19937_64 rng(500 + sequence);
    const Quaternion q = random_rotation(rng);
    const std::vector<Quaternion> z = generate(q, -1200, std::vector<Quaternion>(20), 600 + sequence);
    SmcOptions o;
    o.seed = sequence;
    o.weighting_precision = Precision::float32;
    SmcFilter f32(o);
    o.weighting_precision = Precision::float64;
    SmcFilter f64(o);
    o.seed = sequence + 1000;
    SmcFilter other_seed(o);
    for (std::size_t t = 0; t < z.size(); ++t) {
      const BinghamMixture l = model.measurement_mixture(z[t]);
      f32.step(l);
      f64.step(l);
      other_seed.step(l);
      if (t >= 10) {
        const double e32 = map_error_deg(f32.posterior(), q, t), e64 = map_error_deg(f64.posterior(), q, t);
        const double e_other = map_error_deg(other_seed.posterior(), q, t);
        sum32 += e32;
        sum64 += e64;
        precision_effect += std::abs(e32 - e64) / 50;
        seed_effect += std::abs(e_other - e64) / 50;
      }
    }
  }
  MESSAGE("avg MAP error over the last ten views of 5 sequences: float32 weighting " << sum32 / 50 << " deg, float64 "
          << sum64 / 50 << " deg; mean |difference| per view: precision " << precision_effect << " deg, seed "
          << seed_effect << " deg");
  CHECK(precision_effect < 1.5 * seed_effect);
  CHECK(std::abs(sum32 - sum64) / 50 < 0.1);
}

TEST_CASE("view-classification sequences (synthetic bunny): MAP error over the last ten views of the paper's order") {
  // Three seeded bunny sequences of 20 views (bmm/experiments/synthetic.hpp: 28 training views, a calibrated
  // classifier), the view model with the paper's view kappa -27. The paper reports 4.74 degrees on average
  // for its bunny (sec. III-B); the synthetic bunny is a little easier (experiments/synthetic.hpp), so both filters must
  // stay well below 1.5x that.
  ViewExperimentOptions vo = paper_view_options(ViewObject::bunny);
  vo.sequences = 3;
  vo.seed = 17;
  const ViewExperiment data = generate_view_experiment(vo);
  ViewModelOptions mo;
  mo.directions = data.training_directions;
  mo.view_kappa = -27;
  const ViewClassificationModel model(mo);
  const std::size_t D = model.direction_count();
  double smc_sum = 0, mr_sum = 0;
  std::size_t n = 0;
  for (const SyntheticViewSequence& seq : data.sequences) {
    SmcOptions so;
    so.particles = 20000;
    SmcFilter smc(so);
    MultiplyReduceFilter mr;  // N_max 10
    BinghamMixture z;
    for (std::size_t t = 0; t < seq.size(); ++t) {
      model.measurement_mixture(seq.cameras[t], std::span<const double>(seq.probabilities.data() + t * D, D), z);
      smc.step(z);
      mr.step(z);
      if (t + 10 >= seq.size()) {
        smc_sum += map_error_deg(smc.posterior(), seq.truth, t);
        mr_sum += map_error_deg(mr.posterior(), seq.truth, t);
        ++n;
      }
    }
  }
  MESSAGE("synthetic bunny, avg MAP error over the last ten views of 3 sequences: SMC " << smc_sum / n << " deg, M+R "
          << mr_sum / n << " deg (paper: 4.74)");
  CHECK(smc_sum / n < 1.5 * 4.74);
  CHECK(mr_sum / n < 1.5 * 4.74);
}

TEST_CASE("SMC on flipped sequences: no copies of one particle become the MAP (no late view off by > 20 deg)") {
  // The synthetic filter sequences (bmm synth filter, seeds 1-3: 7 of 20 views flipped by +-90 or 180
  // deg) with p_G, alpha (.99, .01), kappa -60 and -27, 100k particles. After a flipped view one
  // particle drawn from the posterior's uniform component can sit near the flipped measurement and
  // take 1-27% of the weight; resampled, it is ~1000+ copies of one particle. Fitted as a component
  // of its own it would get K = (-1e5, -1e5, -1e5), the concentration clamp, and its peak density
  // would win the MAP (with copies counted as distinct samples, 12 of these 18 runs had a late view
  // 62-169 deg off). A component needs min_inliers effective distinct samples, and the filter passes
  // distinct ancestors with their copy counts. The true posterior stays within a few degrees (all 18
  // runs: <= 4.1 deg measured), so 20 deg is a wide margin for Monte-Carlo noise and far below any
  // flipped hypothesis (>= 90 deg).
  oneapi::tbb::task_arena arena(1);
  double worst = 0;
  const std::uint64_t seeds = test::quick_test_mode() ? 1 : 3;  // per sequence and kappa
  std::size_t runs = 0;
  for (std::uint64_t sequence = 1; sequence <= 3; ++sequence) {
    RotationExperimentOptions ro = paper_rotation_options(RotationObject::filter);
    ro.seed = sequence;
    const RotationExperiment data = generate_rotation_experiment(ro);
    for (const double kappa : {-60.0, -27.0}) {
      GaussianModelOptions go;
      go.kappa = kappa;
      go.alpha = {0.99, 0.01};
      const GaussianMeasurementModel model(go);
      for (std::uint64_t s = 0; s < seeds; ++s, ++runs) {
        SmcOptions o;
        o.seed = 1000 * sequence + 600 + s + (kappa == -27.0 ? 50 : 0);
        o.arena = &arena;
        SmcFilter filter(o);
        MapEstimator map;
        for (std::size_t t = 0; t < data.measurements.size(); ++t) {
          filter.step(model.measurement_mixture(data.measurements[t]));
          if (t < 10) continue;
          MapEstimate e;
          arena.execute([&] { e = map.estimate(filter.posterior(), 77 + t); });
          const double error = angular_distance_deg(e.mode, data.truth);
          CAPTURE(sequence);
          CAPTURE(kappa);
          CAPTURE(s);
          CAPTURE(t);
          CHECK(error < 20.0);
          worst = std::max(worst, error);
          // No posterior component at the concentration clamp.
          for (std::size_t c = 0; c < filter.posterior().size(); ++c)
            CHECK(filter.posterior().component(c).kappa().minCoeff() > 0.5 * FitOptions{}.min_kappa);
        }
      }
    }
  }
  MESSAGE(runs << " SMC runs on the flipped filter sequences: worst late-view MAP error " << worst << " deg");
}

TEST_CASE("SMC recovers after a wrong collapse") {
  // Three consistent p_G measurements of a wrong rotation q_wrong drive the posterior onto it (its
  // MAP there, ~4 deg wide), then only measurements of the true rotation q_true, 90-180 deg away,
  // follow (noise and model as above: kappa -1200, the default p_G, kappa -60, alpha (.95, .05)).
  // The prior particles sit at q_wrong, where every new likelihood is flat (its uniform share), so
  // the filter can move only through the particles its fitted posterior keeps elsewhere: the
  // consensus fit's uniform component (engine/src/sample_consensus.cpp). Once a few of them land near
  // q_true their weights dominate (the ESS falls to 7-457, median 22, in that step) and the
  // posterior jumps over. Measured (20k particles, 150 runs: seeds 900-949 x 90, 135, 180 deg): the
  // uniform share is 0-4.5e-4 after the wrong views, the leftovers of a supported component (the
  // fit's no-support fallback, which keeps min_weight uniform, was entered in none of these runs),
  // and grows while the stale component is refitted; the MAP stays within 5 deg of q_true from true
  // view 4-17 on (median 9), here from views 7, 10, 6 and 9. With the uniform component removed
  // from the fit (a patched copy of the fitter) the MAP stayed >= 87 deg off in all 30 views of
  // all 150 runs: this test fails if the fit keeps nothing uniform. 30 views is the
  // limit, with that margin; the MAP must then be within 5 deg of q_true over the last 5 of them
  // (measured there: <= 2 deg in all 150 runs), far from q_wrong's hypothesis (>= 90 deg).
  constexpr std::size_t kWrongViews = 3, kTrueViews = 30, kLastChecked = 5;
  constexpr double kToleranceDeg = 5;
  const GaussianMeasurementModel model;
  const double angles_deg[] = {90, 120, 150, 180};
  for (std::uint64_t s = 0; s < 4; ++s) {
    std::mt19937_64 rng(900 + s);
    const Quaternion q_true = random_rotation(rng);
    const Eigen::Vector3d axis = test::random_unit(rng).head<3>().normalized();
    const double half = angles_deg[s] * std::numbers::pi / 360;
    const Eigen::Vector3d v = std::sin(half) * axis;
    const Quaternion q_wrong = (Quaternion(std::cos(half), v.x(), v.y(), v.z()) * q_true).normalized();
    CAPTURE(s);
    CAPTURE(angles_deg[s]);
    REQUIRE(angular_distance_deg(q_wrong, q_true) == doctest::Approx(angles_deg[s]).epsilon(1e-9));
    const std::vector<Quaternion> wrong = generate(q_wrong, -1200, std::vector<Quaternion>(kWrongViews), 100 + s);
    const std::vector<Quaternion> right = generate(q_true, -1200, std::vector<Quaternion>(kTrueViews), 200 + s);
    SmcOptions o;
    o.particles = 20000;
    o.seed = s;
    SmcFilter filter(o);
    for (const Quaternion& z : wrong) filter.step(model.measurement_mixture(z));
    // The collapse: the posterior's MAP is q_wrong.
    CHECK(map_error_deg(filter.posterior(), q_wrong, 1) < kToleranceDeg);
    const std::vector<double> errors = true_view_errors(filter, model, right, q_true);
    const std::size_t recovered = recovered_from(errors, kToleranceDeg);
    MESSAGE("SMC after " << kWrongViews << " views of a rotation " << angles_deg[s] << " deg off: MAP within "
            << kToleranceDeg << " deg of the truth from true view " << recovered + 1 << " on (final error "
            << errors.back() << " deg)");
    for (std::size_t t = kTrueViews - kLastChecked; t < kTrueViews; ++t) {
      CAPTURE(t);
      CHECK(errors[t] < kToleranceDeg);
    }
  }
}

TEST_CASE("SMC leaves a wrong collapse onto a narrow measurement") {
  // One p_G measurement of a wrong rotation q_wrong with a very narrow model (kappa -3000, ~1.5 deg)
  // on the uniform prior leaves the weight of the 20k particles on a handful of them (ESS 1-2): the
  // consensus fit supports no component and its heaviest unsupported candidate stands in
  // (engine/src/sample_consensus.cpp); it must keep >= min_weight of the posterior uniform, so that the
  // next prior keeps particles everywhere. Then consistent true views (default p_G, kappa -60) of
  // q_true, 90-180 deg away, must move the MAP there.
  // Measured (120 runs, rng seeds 1900 + i, filter seeds 50 + i, angle 90 + 30 (i mod 4) deg; a
  // counter in a scratch copy of the fitter): the stand-in was entered in 30 runs, 11 of them with
  // leftovers below min_weight (uniform share 0.0042-0.0098 if only the leftovers are kept uniform,
  // 0.01 with the min_weight floor; the other 19 runs are bit-identical either way); 85 runs gave a
  // uniform posterior (not this branch), 5 another non-uniform fit.
  // The MAP was within 5 deg of q_true from true view 2-7 on in all 30 stand-in runs, with and
  // without the floor alike (one run 4 vs 3 views): here the recovery does not depend on it. The
  // slow recoveries (20-40+ views) came from narrow views after >= 1 default view (ESS 100-700, a
  // supported component with uniform share 0-2e-4), not from this branch.
  // Here: runs 17, 35, 42, 48 (one per angle; uniform share 0.0072, 0.0073, 0.0076, 0.0054 without
  // the floor, recovery from true view 3, 5, 3, 3 on). The uniform check fails without the floor;
  // the limit, MAP within 5 deg from true view 10 on, has a margin over the measured <= 7.
  constexpr std::size_t kTrueViews = 15, kRecoveredBy = 10;
  constexpr double kToleranceDeg = 5;
  GaussianModelOptions narrow_options;
  narrow_options.kappa = -3000;
  const GaussianMeasurementModel narrow(narrow_options), model;
  for (const std::uint64_t s : {17, 35, 42, 48}) {
    const double angle_deg = 90 + 30 * static_cast<double>(s % 4);
    std::mt19937_64 rng(1900 + s);
    const Quaternion q_true = random_rotation(rng);
    const Eigen::Vector3d axis = test::random_unit(rng).head<3>().normalized();
    const double half = angle_deg * std::numbers::pi / 360;
    const Eigen::Vector3d v = std::sin(half) * axis;
    const Quaternion q_wrong = (Quaternion(std::cos(half), v.x(), v.y(), v.z()) * q_true).normalized();
    CAPTURE(s);
    CAPTURE(angle_deg);
    REQUIRE(angular_distance_deg(q_wrong, q_true) == doctest::Approx(angle_deg).epsilon(1e-9));
    const Quaternion wrong = generate(q_wrong, -1200, std::vector<Quaternion>(1), 300 + s)[0];
    const std::vector<Quaternion> right = generate(q_true, -1200, std::vector<Quaternion>(kTrueViews), 400 + s);
    SmcOptions o;
    o.particles = 20000;
    o.seed = 50 + s;
    SmcFilter filter(o);
    filter.step(narrow.measurement_mixture(wrong));
    // The collapse: one Bingham at the wrong view and the uniform component, >= min_weight of it.
    const BinghamMixture& collapsed = filter.posterior();
    REQUIRE(collapsed.size() == 2);
    double uniform = 0;
    for (std::size_t i = 0; i < collapsed.size(); ++i)
      if (collapsed.component(i).kappa().isZero(0.0)) uniform += collapsed.weight(i);
    CHECK(uniform >= SampleConsensusOptions{}.min_weight - 1e-12);
    CHECK(uniform < 0.5);
    CHECK(map_error_deg(collapsed, wrong, 1) < kToleranceDeg);  // at the measurement (a noisy view of q_wrong)
    const std::vector<double> errors = true_view_errors(filter, model, right, q_true);
    const std::size_t recovered = recovered_from(errors, kToleranceDeg);
    MESSAGE("SMC after a kappa -3000 view of a rotation " << angle_deg << " deg off (uniform share " << uniform
            << "): MAP within " << kToleranceDeg << " deg of the truth from true view " << recovered + 1 << " on");
    for (std::size_t t = kRecoveredBy - 1; t < kTrueViews; ++t) {
      CAPTURE(t);
      CHECK(errors[t] < kToleranceDeg);
    }
  }
}
