// The filters' prediction for a moving object (OrientationFilter::predict): the SMC particles
// against the composed second moment by Monte Carlo, both posteriors against models/motion.hpp,
// thread invariance, the strong guarantee on bad input, and a tracked rotating object.
#include "bmm/engine/filters.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/motion.hpp"
#include "bmm/models/sampling.hpp"
#include "error_of.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

using namespace bmm;
using bmm::test::check_contains;
using bmm::test::invalid_argument_of;
using bmm::test::random_basis;
using bmm::test::random_rotation;

namespace {

bool same_mixture(const BinghamMixture& a, const BinghamMixture& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a.weight(i) != b.weight(i) || a.component(i).kappa() != b.component(i).kappa() ||
        a.component(i).basis() != b.component(i).basis())
      return false;
  return true;
}

bool same_particles(QuaternionSpan<double> a, QuaternionSpan<double> b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!(a[i].w == b[i].w && a[i].x == b[i].x && a[i].y == b[i].y && a[i].z == b[i].z)) return false;
  return true;
}

QuaternionArray<double> copy_of(QuaternionSpan<double> p) {
  QuaternionArray<double> a(p.size());
  for (std::size_t k = 0; k < a.size(); ++k) a.set(k, p[k]);
  return a;
}

// A rotating object: truth x_t = u_t o x_{t-1}, u_t a few degrees about a slowly turning axis;
// measurements z_t = w_t o x_t with w_t ~ B(kappa (1, 1, 1)) about the identity (paper eq. 15).
struct MovingSequence {
  std::vector<Quaternion> truth, motion, measurements;
};

MovingSequence moving_sequence(std::size_t views, double kappa, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  MovingSequence s;
  const QuaternionArray<double> noise = sample(gaussian_noise(kappa), views, seed + 1);
  Quaternion x = random_rotation(rng);
  for (std::size_t t = 0; t < views; ++t) {
    const double angle = 0.12, turn = 0.05 * static_cast<double>(t);  // ~7 degrees per view
    const Quaternion u = bmm::test::axis_angle(angle, std::cos(turn), std::sin(turn), 0.5);
    if (t > 0) x = (u * x).normalized();
    s.motion.push_back(u);
    s.truth.push_back(x);
    s.measurements.push_back((noise[t] * x).normalized());
  }
  return s;
}

// The MAP error in degrees after each view, fusing `s` with or without the prediction.
std::vector<double> tracking_errors(OrientationFilter& filter, const MovingSequence& s, bool predict,
                                    const Bingham& process_noise) {
  GaussianModelOptions go;
  go.kappa = -120;
  const GaussianMeasurementModel model(go);
  MapOptions mo;
  mo.samples = 20000;
  MapEstimator map(mo);
  std::vector<double> errors;
  for (std::size_t t = 0; t < s.measurements.size(); ++t) {
    if (predict && t > 0) filter.predict(s.motion[t], process_noise);
    filter.step(model.measurement_mixture(s.measurements[t]));
    errors.push_back(angular_distance_deg(map.estimate(filter.posterior(), t).mode, s.truth[t]));
  }
  return errors;
}

double mean_of_last(const std::vector<double>& v, std::size_t n) {
  double sum = 0;
  for (std::size_t i = v.size() - n; i < v.size(); ++i) sum += v[i];
  return sum / static_cast<double>(n);
}

}  // namespace

TEST_CASE("SMC predict: the particles follow n o u o x (scatter within 5 standard errors)") {
  std::mt19937_64 rng(21);
  const Bingham prior(Eigen::Vector3d(-900, -480, -27), random_basis(rng));
  const Quaternion u = random_rotation(rng);
  for (const Bingham& noise : {gaussian_noise(-60), Bingham(Eigen::Vector3d(-300, -100, -20), random_basis(rng))}) {
    SmcOptions o;
    o.particles = 100000;
    o.seed = 3;
    SmcFilter filter(o);
    filter.reset(BinghamMixture(prior));  // i.i.d. exact samples of the prior
    filter.predict(u, noise);
    const QuaternionSpan<double> p = filter.particles();
    const auto n = static_cast<double>(p.size());
    Eigen::Matrix4d sum = Eigen::Matrix4d::Zero(), sum_sq = Eigen::Matrix4d::Zero();
    double worst_norm = 0;
    for (std::size_t k = 0; k < p.size(); ++k) {
      const Eigen::Vector4d x = p[k].wxyz();
      worst_norm = std::max(worst_norm, std::abs(x.norm() - 1));
      const Eigen::Matrix4d xx = x * x.transpose();
      sum += xx;
      sum_sq += xx.cwiseProduct(xx);
    }
    CHECK(worst_norm <= 1e-15);
    const Eigen::Matrix4d expected = composed_scatter(noise.scatter(), rotated(prior, u).scatter());
    // 10 entries at 5 sigma each (i.i.d. particles): family-wise false alarm below 1e-5.
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) {
        const double mean = sum(i, j) / n;
        const double standard_error = std::sqrt((sum_sq(i, j) / n - mean * mean) / n);
        CAPTURE(i);
        CAPTURE(j);
        CHECK(std::abs(mean - expected(i, j)) <= 5 * standard_error + 1e-15);
      }
    // The posterior mixture is the moment-matched prediction of models/motion.hpp.
    BinghamMixture expected_posterior;
    predict(BinghamMixture(prior), u, noise, expected_posterior);
    CHECK(same_mixture(filter.posterior(), expected_posterior));
  }
}

TEST_CASE("M+R predict: the posterior is models/motion.hpp's predict of the previous one") {
  std::mt19937_64 rng(22);
  const GaussianMeasurementModel model;
  MultiplyReduceOptions o;
  o.n_max = 5;
  MultiplyReduceFilter filter(o);
  const Bingham noise = gaussian_noise(-400);
  for (int t = 0; t < 6; ++t) {
    filter.step(model.measurement_mixture(random_rotation(rng)));
    const BinghamMixture before = filter.posterior();
    const Quaternion u = random_rotation(rng);
    filter.predict(u, noise);
    BinghamMixture expected;
    predict(before, u, noise, expected);
    CHECK(same_mixture(filter.posterior(), expected));
    CHECK(filter.steps() == static_cast<std::size_t>(t + 1));
  }
}

TEST_CASE("predict(u) without noise: the particles are u o x, the mixtures rotated exactly") {
  std::mt19937_64 rng(24);
  const GaussianMeasurementModel model;
  SmcOptions so;
  so.particles = 5000;
  SmcFilter smc(so);
  MultiplyReduceFilter mr;
  for (int t = 0; t < 3; ++t) {
    const BinghamMixture l = model.measurement_mixture(random_rotation(rng));
    smc.step(l);
    mr.step(l);
  }
  const Quaternion u = random_rotation(rng);
  const QuaternionArray<double> before = copy_of(smc.particles());
  for (OrientationFilter* f : {static_cast<OrientationFilter*>(&smc), static_cast<OrientationFilter*>(&mr)}) {
    CAPTURE(f->name());
    const BinghamMixture posterior = f->posterior();
    f->predict(u);
    BinghamMixture expected;
    rotated(posterior, u, expected);
    CHECK(same_mixture(f->posterior(), expected));
    for (std::size_t i = 0; i < posterior.size(); ++i)
      CHECK(f->posterior().component(i).kappa() == posterior.component(i).kappa());
  }
  double worst = 0;
  for (std::size_t k = 0; k < before.size(); ++k)
    worst = std::max(worst, ((u * before[k]).wxyz() - smc.particles()[k].wxyz()).cwiseAbs().maxCoeff());
  // Four products summed per component (FMA or not) and the renormalization: a few ulp of 1.
  CHECK(worst <= 8 * std::numeric_limits<double>::epsilon());
  check_contains(invalid_argument_of([&] { smc.predict(Quaternion(0, 0, 0, 0)); }), {"rotated: rotation u"});
}

TEST_CASE("predict gives the same particles and posteriors on 1 and 2 threads") {
  const MovingSequence s = moving_sequence(8, -120, 5);
  const GaussianMeasurementModel model;
  const Bingham noise = gaussian_noise(-300);
  SmcOptions o;
  o.particles = 20000;
  o.seed = 9;
  o.threads = 1;
  SmcFilter one(o);
  o.threads = 2;
  SmcFilter two(o);
  for (std::size_t t = 0; t < s.measurements.size(); ++t) {
    const BinghamMixture l = model.measurement_mixture(s.measurements[t]);
    for (SmcFilter* f : {&one, &two}) {
      f->predict(s.motion[t], noise);
      f->predict(s.motion[t], noise);  // two predictions between steps: their own seeds
      f->step(l);
    }
    CHECK(same_particles(one.particles(), two.particles()));
    CHECK(same_mixture(one.posterior(), two.posterior()));
  }
}

TEST_CASE("predict refuses a non-unit rotation and leaves the filter as it was") {
  const GaussianMeasurementModel model;
  const Bingham noise = gaussian_noise(-100);
  SmcOptions so;
  so.particles = 5000;
  SmcFilter smc(so);
  MultiplyReduceFilter mr;
  for (OrientationFilter* f : {static_cast<OrientationFilter*>(&smc), static_cast<OrientationFilter*>(&mr)}) {
    CAPTURE(f->name());
    f->step(model.measurement_mixture(Quaternion(1, 0, 0, 0)));
    const BinghamMixture before = f->posterior();
    const QuaternionArray<double> particles_before = copy_of(smc.particles());
    check_contains(invalid_argument_of([&] { f->predict(Quaternion(1, 1, 0, 0), noise); }),
                   {"predict: rotation u", "expected a unit quaternion"});
    CHECK(same_mixture(f->posterior(), before));
    CHECK(same_particles(smc.particles(), particles_before.view()));
    CHECK(f->steps() == 1);
  }
}

TEST_CASE("a rotating object is tracked with predict and lost without it, in both filters") {
  // ~7 degrees of known motion per view, measurement noise kappa -120 (68% within 14 degrees).
  // Without the prediction the static filters average over the whole path; with it the MAP error over
  // the last 10 of 40 views stays at the measurement-averaging level.
  const MovingSequence s = moving_sequence(40, -120, 7);
  const Bingham process_noise = gaussian_noise(-4000);
  SmcOptions so;
  so.particles = 20000;
  so.seed = 2;
  MultiplyReduceOptions mo;
  mo.n_max = 5;
  for (const bool smc : {true, false}) {
    CAPTURE(smc);
    std::unique_ptr<OrientationFilter> with, without;
    if (smc) {
      with = std::make_unique<SmcFilter>(so);
      without = std::make_unique<SmcFilter>(so);
    } else {
      with = std::make_unique<MultiplyReduceFilter>(mo);
      without = std::make_unique<MultiplyReduceFilter>(mo);
    }
    const double tracked = mean_of_last(tracking_errors(*with, s, true, process_noise), 10);
    const double lost = mean_of_last(tracking_errors(*without, s, false, process_noise), 10);
    MESSAGE((smc ? "SMC" : "M+R") << ": mean MAP error over the last 10 views " << tracked << " deg with predict, "
                                  << lost << " deg without");
    CHECK(tracked < 6);
    CHECK(lost > 4 * tracked);
  }
}
