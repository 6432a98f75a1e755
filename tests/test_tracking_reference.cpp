// Tracking against an independent reference: a bootstrap particle filter written here, with many more
// particles, on the true model of generated moving sequences (issue: spin about a fixed axis and
// tumble about a new axis each view, 5-15 degrees per view, process noise KP = -2000, 10% outliers).
//
// Truth and data: x_0 uniform, x_t = n_t o u_t o x_{t-1}, n_t ~ B(KP (1,1,1)) about the identity;
// z_t = w_t o x_t with w_t ~ B(kappa (1,1,1)) (probability 0.9) or z_t uniform (0.1): exactly the
// measurement model p_G with alpha = (0.9, 0.1), so every filter here works on the true model.
// Reference: 300,000 particles, uniform start, per view propagate (a noise sample each), weight by
// p_G(z_t | x), estimate by the weighted scatter's principal eigenvector, resample (systematic). It
// shares no code with the engine's filters beyond the Bingham density and sampler (tested elsewhere).
// Goals: the library's SMC (100k particles) and M+R (N_max 10) MAP errors within 1.25x of the
// reference's on average after the first five views, no view beyond 20 degrees after the first five;
// the static filters fail.
#include "bmm/engine/filters.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

using namespace bmm;

namespace {

constexpr double kProcessKappa = -2000;
constexpr double kMeasurementKappa = -240;  // 68% of w_t within 9.8 degrees
constexpr double kOutlierFraction = 0.1;
constexpr std::size_t kViews = 20;
constexpr std::uint64_t kSequences = 8;

struct Sequence {
  std::vector<Quaternion> truth, motion, measurements;
};

Quaternion about(const Eigen::Vector3d& axis, double radians) {
  const Eigen::Vector3d a = axis.normalized() * std::sin(radians / 2);
  return {std::cos(radians / 2), a.x(), a.y(), a.z()};
}

Sequence moving_sequence(bool tumble, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0, 1);
  const QuaternionArray<double> process = sample(gaussian_noise(kProcessKappa), kViews, seed + 100);
  const QuaternionArray<double> noise = sample(gaussian_noise(kMeasurementKappa), kViews, seed + 200);
  const auto random_axis = [&] { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)); };
  const Eigen::Vector3d spin_axis = random_axis();
  Sequence s;
  Quaternion x = test::random_rotation(rng);
  for (std::size_t t = 0; t < kViews; ++t) {
    Quaternion u;
    if (t > 0) {
      const double degrees = 5 + 10 * uniform(rng);
      u = about(tumble ? random_axis() : spin_axis, degrees * std::numbers::pi / 180);
      x = (process[t] * u * x).normalized();
    }
    s.motion.push_back(u);
    s.truth.push_back(x);
    s.measurements.push_back(uniform(rng) < kOutlierFraction ? test::random_rotation(rng) : (noise[t] * x).normalized());
  }
  return s;
}

GaussianMeasurementModel true_model() {
  GaussianModelOptions o;
  o.kappa = kMeasurementKappa;
  o.alpha = {1 - kOutlierFraction, kOutlierFraction};
  return GaussianMeasurementModel(o);
}

// The bootstrap particle filter of the file comment; returns the error of its estimate per view.
std::vector<double> reference_errors(const Sequence& s, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  const Bingham noise = gaussian_noise(kProcessKappa), w = gaussian_noise(kMeasurementKappa);
  const double outlier_density = Bingham::uniform().density(Eigen::Vector4d(1, 0, 0, 0));
  std::vector<Quaternion> x(n), resampled(n);
  for (auto& q : x) q = test::random_rotation(rng);
  std::vector<double> weight(n), cumulative(n);
  std::vector<double> errors;
  for (std::size_t t = 0; t < s.measurements.size(); ++t) {
    if (t > 0) {
      const QuaternionArray<double> n_t = sample(noise, n, seed + 1000 + t);
      for (std::size_t i = 0; i < n; ++i) x[i] = (n_t[i] * s.motion[t] * x[i]).normalized();
    }
    // p_G(z | x) = alpha1 B(z o x*; kappa) + alpha2 / |S^3|.
    const Quaternion& z = s.measurements[t];
    double total = 0;
    Eigen::Matrix4d scatter = Eigen::Matrix4d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      weight[i] = (1 - kOutlierFraction) * w.density(z * x[i].conjugate()) + kOutlierFraction * outlier_density;
      total += weight[i];
      scatter += weight[i] * x[i].wxyz() * x[i].wxyz().transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(scatter / total);
    errors.push_back(angular_distance_deg(Quaternion::from_wxyz(eig.eigenvectors().col(3)), s.truth[t]));
    // Systematic resampling.
    double running = 0;
    for (std::size_t i = 0; i < n; ++i) cumulative[i] = running += weight[i] / total;
    const double offset = uniform(rng);
    std::size_t j = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double target = (static_cast<double>(i) + offset) / static_cast<double>(n);
      while (j + 1 < n && cumulative[j] < target) ++j;
      resampled[i] = x[j];
    }
    std::swap(x, resampled);
  }
  return errors;
}

std::vector<double> filter_errors(OrientationFilter& filter, const Sequence& s, bool predict) {
  const GaussianMeasurementModel model = true_model();
  const Bingham noise = gaussian_noise(kProcessKappa);
  MapEstimator map{MapOptions{}};
  std::vector<double> errors;
  for (std::size_t t = 0; t < s.measurements.size(); ++t) {
    if (predict && t > 0) filter.predict(s.motion[t], noise);
    filter.step(model.measurement_mixture(s.measurements[t]));
    errors.push_back(angular_distance_deg(map.estimate(filter.posterior(), 7 + t).mode, s.truth[t]));
  }
  return errors;
}

double mean(const std::vector<double>& v) {
  double sum = 0;
  for (double e : v) sum += e;
  return sum / static_cast<double>(v.size());
}

double worst_after(const std::vector<double>& v, std::size_t first) {
  return *std::max_element(v.begin() + static_cast<std::ptrdiff_t>(first), v.end());
}

}  // namespace

TEST_CASE("tracking spin and tumble: SMC and M+R within 1.25x of a 300k-particle bootstrap filter on the true model") {
  // Eight sequences (four spin, four tumble) of 20 views, averaged over views 5-19 (120 views). The
  // bound is the goal; on six seed sets of eight the ratios measured 0.99-1.01 for both.
  std::vector<double> reference, smc, mr, smc_static, mr_static;
  for (std::uint64_t k = 0; k < kSequences; ++k) {
    const Sequence s = moving_sequence(/*tumble=*/k % 2 == 1, 40 + k);
    const std::vector<double> r = reference_errors(s, 300000, 500 + k);
    SmcOptions so;
    so.seed = 60 + k;
    MultiplyReduceOptions mo;
    SmcFilter smc_filter(so), smc_still(so);
    MultiplyReduceFilter mr_filter(mo), mr_still(mo);
    const std::vector<double> e_smc = filter_errors(smc_filter, s, true), e_mr = filter_errors(mr_filter, s, true);
    const std::vector<double> e_smc0 = filter_errors(smc_still, s, false), e_mr0 = filter_errors(mr_still, s, false);
    CAPTURE(k);
    CHECK(worst_after(e_smc, 5) <= 20);
    CHECK(worst_after(e_mr, 5) <= 20);
    // The averages leave out the first five views, where an early outlier can leave the posterior
    // bimodal and a MAP (the filters') and a mean (the reference's) estimate differ by design.
    const auto after_five = [](std::vector<double>& all, const std::vector<double>& e) {
      all.insert(all.end(), e.begin() + 5, e.end());
    };
    after_five(reference, r);
    after_five(smc, e_smc);
    after_five(mr, e_mr);
    after_five(smc_static, e_smc0);
    after_five(mr_static, e_mr0);
  }
  MESSAGE("mean MAP error over views 5-19 of 8 sequences: reference " << mean(reference) << " deg, SMC " << mean(smc) << ", M+R "
                                                     << mean(mr) << "; static SMC " << mean(smc_static) << ", static M+R "
                                                     << mean(mr_static));
  CHECK(mean(smc) <= 1.25 * mean(reference));
  CHECK(mean(mr) <= 1.25 * mean(reference));
  // Without the prediction the posterior lags behind the motion: visibly worse (measured > 7x).
  CHECK(mean(smc_static) > 3 * mean(reference));
  CHECK(mean(mr_static) > 3 * mean(reference));
}
