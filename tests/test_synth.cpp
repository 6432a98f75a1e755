// Synthetic generators (bmm/experiments/synthetic.hpp) and the mixture JSON (bmm/io/mixture_json.hpp).
//
// The generators are checked for the statistics they promise, each against an independent
// computation with a stated Monte-Carlo error bar: the fraction of rotation errors below the stated
// 68% angle (binomial, critical value 4 sigma), the mean error (the Maxwell mean 2 sigma sqrt(2/pi)),
// for the heavy law also the tail fractions above 10 and 20 degrees and the outlier-view fraction
// (binomial, 4 sigma, against the scale-mixture CDF integrated by quadrature),
// the flip counts and positions, the classifier's mean output against the documented confusion
// t(d) (4.5 sigma per component), and its argmax statistics against a Dirichlet simulated with
// <random>'s gamma distribution (two-sample, 4 sigma).
#include "bmm/io/error.hpp"
#include "bmm/io/mixture_json.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/experiments/synthetic.hpp"

#include "error_of.hpp"
#include "temp_dir.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

using namespace bmm;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180;

using bmm::test::check_contains;
using bmm::test::invalid_argument_of;
using bmm::test::TempDir;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const Quaternion& a, const Quaternion& b) {
  return same_bits(a.w, b.w) && same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z);
}

Quaternion about_z(double deg) { return {std::cos(deg * kDeg / 2), 0, 0, std::sin(deg * kDeg / 2)}; }

// The rotation error modulo the 4-fold group about z: min_s angle(z o s*, q).
double symmetric_error_deg(const Quaternion& z, const Quaternion& q) {
  double best = 180;
  for (double deg : {0.0, 90.0, 180.0, 270.0}) best = std::min(best, angular_distance_deg(z * about_z(deg).conjugate(), q));
  return best;
}

// The Maxwell CDF by Gauss-Legendre quadrature of its density sqrt(2/pi) x^2 exp(-x^2/2) (sigma = 1):
// independent of the closed form the library bisects on.
double maxwell_cdf_by_quadrature(double x) {
  std::vector<double> nodes, weights;
  bmm::test::gauss_legendre(64, nodes, weights);
  double sum = 0;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const double t = x * nodes[i];
    sum += weights[i] * x * std::sqrt(2 / kPi) * t * t * std::exp(-t * t / 2);
  }
  return sum;
}

}  // namespace

TEST_CASE("maxwell_quantile inverts the chi_3 CDF, tangent_noise_sigma scales it") {
  for (double p : {0.05, 0.5, 0.68, 0.95, 0.999}) {
    const double x = maxwell_quantile(p);
    CHECK(maxwell_cdf_by_quadrature(x) == doctest::Approx(p).epsilon(1e-12));
  }
  // The 68% point: chi^2_3 quantile 3.50589 (tables), sqrt = 1.8724002 (the closed form bisected in Python).
  CHECK(maxwell_quantile(0.68) == doctest::Approx(1.8724001590921).epsilon(1e-12));
  CHECK(tangent_noise_sigma(4.4, 0.68) == doctest::Approx(4.4 / maxwell_quantile(0.68)));
  CHECK_THROWS_AS(maxwell_quantile(1), std::invalid_argument);
  CHECK_THROWS_AS(maxwell_quantile(0), std::invalid_argument);
  CHECK_THROWS_AS(tangent_noise_sigma(-1, 0.68), std::invalid_argument);
}

TEST_CASE("III-A gaussian noise: 68% of the rotation errors lie below 4.4 / 4.4 / 6.9 degrees") {
  // N = 20,000 views: the fraction below theta_68 is binomial with sd sqrt(.68 .32 / N) = 0.0033;
  // accepted within 4 sd (0.0132). The mean error is the Maxwell mean 2 sigma sqrt(2/pi), the error
  // sd is sigma sqrt(3 - 8/pi) = 0.6734 sigma: accepted within 4 sd / sqrt(N).
  constexpr std::size_t N = 20000;
  for (const RotationObject object : {RotationObject::valve, RotationObject::control, RotationObject::filter}) {
    CAPTURE(object_name(object));
    RotationExperimentOptions o = paper_rotation_options(object);
    const double theta = object == RotationObject::filter ? 6.9 : 4.4;
    CHECK(o.error_quantile_deg == theta);
    CHECK(o.noise == RotationNoise::gaussian);  // the paper's settings use the gaussian law
    o.views = N;
    o.seed = 11;
    const RotationExperiment e = generate_rotation_experiment(o);
    REQUIRE(e.measurements.size() == N);
    std::vector<double> errors(N);
    for (std::size_t t = 0; t < N; ++t) {
      const Quaternion& z = e.measurements[t];
      CHECK(std::abs(z.norm() - 1) < 1e-14);
      // Recomputed from z and the truth, not taken from noise_deg; for the filter modulo its symmetry.
      errors[t] = object == RotationObject::filter ? symmetric_error_deg(z, e.truth) : angular_distance_deg(z, e.truth);
      CHECK(errors[t] == doctest::Approx(e.noise_deg[t]).epsilon(1e-9).scale(1));
    }
    const double below = static_cast<double>(std::count_if(errors.begin(), errors.end(), [&](double x) { return x <= theta; })) / N;
    const double sd = std::sqrt(0.68 * 0.32 / N);
    CHECK(std::abs(below - 0.68) <= 4 * sd);
    std::vector<double> sorted = errors;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(0.68 * N), sorted.end());
    MESSAGE(object_name(object) << ": fraction below " << theta << " deg = " << below << ", empirical 68% quantile = "
                                << sorted[static_cast<std::size_t>(0.68 * N)] << " deg, sigma = " << e.sigma_deg << " deg");
    double mean = 0;
    for (double x : errors) mean += x / N;
    const double sigma = theta / maxwell_quantile(0.68);
    CHECK(e.sigma_deg == doctest::Approx(sigma));
    for (double c : e.noise_scale) CHECK(c == 1);
    CHECK(std::abs(mean - 2 * sigma * std::sqrt(2 / kPi)) <= 4 * 0.6734 * sigma / std::sqrt(double(N)));
    // Isotropy: the mean of the noise rotation vector's direction is 0 (|mean unit axis| ~ 1/sqrt(N) per component).
    Eigen::Vector3d axis_mean = Eigen::Vector3d::Zero();
    for (std::size_t t = 0; t < N; ++t) {
      Quaternion w = e.measurements[t] * (e.truth * about_z(e.flip_deg[t])).conjugate();
      if (w.w < 0) w = -w;
      axis_mean += Eigen::Vector3d(w.x, w.y, w.z).normalized() / N;
    }
    CHECK(axis_mean.norm() <= 4 * std::sqrt(1.0 / N));  // each component has sd sqrt(1/(3N))
  }
}

TEST_CASE("III-A heavy noise: 68% below 4.4 / 4.4 / 6.9 degrees, with the scale mixture's tail") {
  // The law: per view, c = s with probability eps, else 1; |omega| / (c sigma) is chi_3. Expected
  // fractions from the mixture CDF with the chi_3 CDF integrated by quadrature (not the library's
  // closed form). N = 40,000 views; every fraction f is binomial, sd sqrt(f (1 - f) / N) (0.0023 at
  // 0.68, 0.0016 at 0.12); accepted within 4 sd. The mean error of each kind of view is the Maxwell
  // mean 2 c sigma sqrt(2/pi), sd 0.6734 c sigma: within 4 sd / sqrt(count).
  constexpr std::size_t N = 40000;
  const auto binomial_ok = [&](double observed, double expected) {
    return std::abs(observed - expected) <= 4 * std::sqrt(expected * (1 - expected) / N);
  };
  for (const RotationObject object : {RotationObject::valve, RotationObject::control, RotationObject::filter}) {
    CAPTURE(object_name(object));
    RotationExperimentOptions o = paper_rotation_options(object);
    o.noise = RotationNoise::heavy;
    const double theta = object == RotationObject::filter ? 6.9 : 4.4, eps = o.outlier_fraction, s = o.outlier_scale;
    CHECK(eps == 0.15);
    CHECK(s == 5);
    o.views = N;
    o.seed = 13;
    const RotationExperiment e = generate_rotation_experiment(o);
    REQUIRE(e.measurements.size() == N);
    const double sigma = e.sigma_deg;
    const auto mixture_cdf = [&](double deg) {
      return (1 - eps) * maxwell_cdf_by_quadrature(deg / sigma) + eps * maxwell_cdf_by_quadrature(deg / (s * sigma));
    };
    // sigma is calibrated: the mixture puts p = 0.68 below theta (and is below the gaussian sigma).
    CHECK(mixture_cdf(theta) == doctest::Approx(0.68).epsilon(1e-10));
    CHECK(sigma < tangent_noise_sigma(theta, 0.68));

    std::size_t outliers = 0, below = 0, above10 = 0, above20 = 0, above3theta = 0;
    double mean_inlier = 0, mean_outlier = 0;
    for (std::size_t t = 0; t < N; ++t) {
      // The error of z_t against q o s_t (the flip from the truth record; modulo the symmetry would be
      // wrong here: an outlier view of the filter can be more than 45 degrees off).
      const double error = angular_distance_deg(e.measurements[t], e.truth * about_z(e.flip_deg[t]));
      CHECK(error == doctest::Approx(e.noise_deg[t]).epsilon(1e-9).scale(1));
      REQUIRE((e.noise_scale[t] == 1 || e.noise_scale[t] == s));
      const bool outlier = e.noise_scale[t] == s;
      outliers += outlier;
      (outlier ? mean_outlier : mean_inlier) += error;
      below += error <= theta;
      above10 += error > 10;
      above20 += error > 20;
      above3theta += error > 3 * theta;
    }
    const double n_out = static_cast<double>(outliers), n_in = static_cast<double>(N - outliers);
    mean_outlier /= n_out;
    mean_inlier /= n_in;
    const double f_below = double(below) / N, f10 = double(above10) / N, f20 = double(above20) / N;
    MESSAGE(object_name(object) << ": sigma " << sigma << " deg; below " << theta << ": " << f_below << " (0.68); above 10: " << f10
                                << " (" << 1 - mixture_cdf(10) << "); above 20: " << f20 << " (" << 1 - mixture_cdf(20)
                                << "); outlier views " << n_out / N << " (0.15)");
    CHECK(binomial_ok(f_below, 0.68));
    CHECK(binomial_ok(n_out / N, eps));
    CHECK(binomial_ok(f10, 1 - mixture_cdf(10)));
    CHECK(binomial_ok(f20, 1 - mixture_cdf(20)));
    // The tail is real: beyond 3 theta the gaussian law has ~1e-5 of the views (chi_3 above 5.6),
    // the heavy one about 10% (valve 9.5%, filter 9.7%).
    const double gaussian_tail = 1 - maxwell_cdf_by_quadrature(3 * theta / tangent_noise_sigma(theta, 0.68));
    CHECK(gaussian_tail < 1e-4);
    CHECK(double(above3theta) / N > 1000 * gaussian_tail);
    CHECK(binomial_ok(double(above3theta) / N, 1 - mixture_cdf(3 * theta)));
    const double maxwell_mean = 2 * std::sqrt(2 / kPi);
    CHECK(std::abs(mean_inlier - maxwell_mean * sigma) <= 4 * 0.6734 * sigma / std::sqrt(n_in));
    CHECK(std::abs(mean_outlier - maxwell_mean * s * sigma) <= 4 * 0.6734 * s * sigma / std::sqrt(n_out));
  }
}

TEST_CASE("III-A heavy noise: the gaussian draws rescaled per view, heavy_noise_sigma inverts the mixture CDF") {
  // One seed: same truth, flips and noise axes; view t's noise angle is the gaussian one times
  // c_t sigma_heavy / sigma_gaussian (all angles far below 180 deg, so no wrap-round).
  RotationExperimentOptions gaussian = paper_rotation_options(RotationObject::filter);
  gaussian.views = 200;
  gaussian.seed = 4;
  RotationExperimentOptions heavy = gaussian;
  heavy.noise = RotationNoise::heavy;
  const RotationExperiment h = generate_rotation_experiment(heavy), g = generate_rotation_experiment(gaussian);
  CHECK(same_bits(h.truth, g.truth));
  std::size_t outliers = 0;
  for (std::size_t t = 0; t < 200; ++t) {
    CHECK(h.flip_deg[t] == g.flip_deg[t]);
    outliers += h.noise_scale[t] != 1;
    CHECK(h.noise_deg[t] == doctest::Approx(g.noise_deg[t] * h.noise_scale[t] * h.sigma_deg / g.sigma_deg).epsilon(1e-9));
    // Same axis: the noise rotations' vector parts are parallel.
    const auto axis = [](const RotationExperiment& e, std::size_t i) {
      Quaternion w = e.measurements[i] * (e.truth * about_z(e.flip_deg[i])).conjugate();
      if (w.w < 0) w = -w;
      return Eigen::Vector3d(w.x, w.y, w.z).normalized();
    };
    CHECK(axis(h, t).dot(axis(g, t)) == doctest::Approx(1).epsilon(1e-9));
  }
  CHECK(outliers > 0);

  // The calibration, against the quadrature CDF; the limits eps = 0 and s = 1 are the gaussian sigma.
  using Case = std::tuple<double, double, double>;  // angle, eps, s
  for (const auto& [angle, eps, s] : std::initializer_list<Case>{{4.4, 0.15, 5.0}, {6.9, 0.15, 5.0}, {4.4, 0.5, 3.0}, {30.0, 0.9, 20.0}}) {
    const double sigma = heavy_noise_sigma(angle, 0.68, eps, s);
    CHECK((1 - eps) * maxwell_cdf_by_quadrature(angle / sigma) + eps * maxwell_cdf_by_quadrature(angle / (s * sigma)) ==
          doctest::Approx(0.68).epsilon(1e-10));
    CHECK(maxwell_cdf(angle / sigma) == doctest::Approx(maxwell_cdf_by_quadrature(angle / sigma)).epsilon(1e-12));
  }
  CHECK(heavy_noise_sigma(4.4, 0.68, 0.15, 5) == doctest::Approx(2.05142).epsilon(1e-5));  // bisected in Python
  CHECK(heavy_noise_sigma(4.4, 0.68, 0, 5) == doctest::Approx(tangent_noise_sigma(4.4, 0.68)).epsilon(1e-14));
  CHECK(heavy_noise_sigma(4.4, 0.68, 0.3, 1) == doctest::Approx(tangent_noise_sigma(4.4, 0.68)).epsilon(1e-14));
  check_contains(invalid_argument_of([] { heavy_noise_sigma(4.4, 0.68, 1, 5); }), {"fraction = 1", "[0, 1)"});
  check_contains(invalid_argument_of([] { heavy_noise_sigma(4.4, 0.68, 0.1, 0.5); }), {"scale = 0.5", ">= 1"});
  check_contains(invalid_argument_of([] { heavy_noise_sigma(0, 0.68, 0.1, 5); }), {"angle = 0"});
  check_contains(invalid_argument_of([] { heavy_noise_sigma(4.4, 1, 0.1, 5); }), {"p = 1"});
  CHECK(maxwell_cdf(-1) == 0);
  CHECK(maxwell_cdf(0) == 0);
}

TEST_CASE("III-A filter: 7 of 20 flipped by +-90 or 180 degrees about z, 6 of them in the last ten") {
  std::vector<int> early_position_count(10, 0);
  int angle_count[3] = {0, 0, 0};  // +90, -90, 180
  constexpr int kSeeds = 200;
  for (std::uint64_t seed = 0; seed < kSeeds; ++seed) {
    RotationExperimentOptions o = paper_rotation_options(RotationObject::filter);
    o.seed = seed;
    o.noise = seed % 2 ? RotationNoise::heavy : RotationNoise::gaussian;  // the flips do not depend on the law
    const RotationExperiment e = generate_rotation_experiment(o);
    REQUIRE(e.measurements.size() == 20);
    int flips = 0, late = 0;
    for (std::size_t t = 0; t < 20; ++t) {
      const double f = e.flip_deg[t];
      if (f == 0) {
        CHECK(angular_distance_deg(e.measurements[t], e.truth) == doctest::Approx(e.noise_deg[t]).epsilon(1e-9).scale(1));
        continue;
      }
      ++flips;
      late += t >= 10;
      if (t < 10) ++early_position_count[t];
      REQUIRE((f == 90 || f == -90 || f == 180));
      ++angle_count[f == 90 ? 0 : f == -90 ? 1 : 2];
      // z = w o q o s: the flip is about the OBJECT's z axis, and the rest is the noise.
      CHECK(angular_distance_deg(e.measurements[t], e.truth * about_z(f)) ==
            doctest::Approx(e.noise_deg[t]).epsilon(1e-9).scale(1));
      // At least |flip| - noise off (triangle inequality on SO(3)); > 60 for the views of scale 1, whose
      // noise (sigma 3.2 deg) stays far below 30 deg.
      CHECK(angular_distance_deg(e.measurements[t], e.truth) >= std::abs(f) - e.noise_deg[t] - 1e-9);
      if (e.noise_scale[t] == 1) CHECK(angular_distance_deg(e.measurements[t], e.truth) > 60);
    }
    CHECK(flips == 7);
    CHECK(late == 6);
  }
  // The early flip is uniform over views 0..9: each is hit with probability 1 - 0.9^200 ~ 1 - 7e-10.
  for (int c : early_position_count) CHECK(c > 0);
  // Angles uniform over the three: 1400 flips, each count ~ Bin(1400, 1/3), sd 17.6; within 4.5 sd.
  for (int c : angle_count) CHECK(std::abs(c - 1400.0 / 3) <= 4.5 * std::sqrt(1400.0 * 2 / 9));
  // valve and control: no flips.
  for (const RotationObject object : {RotationObject::valve, RotationObject::control}) {
    const RotationExperiment e = generate_rotation_experiment(paper_rotation_options(object));
    for (double f : e.flip_deg) CHECK(f == 0);
  }
}

TEST_CASE("III-A generator: deterministic in the seed, options validated by name") {
  RotationExperimentOptions o = paper_rotation_options(RotationObject::filter);
  o.seed = 5;
  const RotationExperiment a = generate_rotation_experiment(o), b = generate_rotation_experiment(o);
  CHECK(same_bits(a.truth, b.truth));
  for (std::size_t t = 0; t < a.measurements.size(); ++t) {
    CHECK(same_bits(a.measurements[t], b.measurements[t]));
    CHECK(a.flip_deg[t] == b.flip_deg[t]);
  }
  o.seed = 6;
  const RotationExperiment c = generate_rotation_experiment(o);
  CHECK_FALSE(same_bits(a.truth, c.truth));
  CHECK_FALSE(same_bits(a.measurements[0], c.measurements[0]));
  // One seed, three objects: the object selects the streams.
  RotationExperimentOptions valve = paper_rotation_options(RotationObject::valve), control = paper_rotation_options(RotationObject::control);
  valve.seed = control.seed = 5;
  CHECK_FALSE(same_bits(generate_rotation_experiment(valve).truth, generate_rotation_experiment(control).truth));

  const auto error = [](auto change) {
    RotationExperimentOptions bad = paper_rotation_options(RotationObject::filter);
    change(bad);
    CHECK_FALSE(bad.IsValid());
    return invalid_argument_of([&] { generate_rotation_experiment(bad); });
  };
  check_contains(error([](auto& x) { x.views = 0; }), {"views = 0"});
  check_contains(error([](auto& x) { x.error_quantile_deg = -1; }), {"error_quantile_deg = -1", "(0, 90]"});
  check_contains(error([](auto& x) { x.error_quantile_deg = NAN; }), {"error_quantile_deg"});
  check_contains(error([](auto& x) { x.quantile_probability = 1; }), {"quantile_probability = 1"});
  check_contains(error([](auto& x) { x.symmetry_folds = 1; }), {"symmetry_folds >= 2"});
  check_contains(error([](auto& x) { x.symmetry_axis = Eigen::Vector3d::Zero(); }), {"symmetry_axis"});
  check_contains(error([](auto& x) { x.late_flips = 8; }), {"late_flips = 8", "flips = 7"});
  check_contains(error([](auto& x) { x.views = 9; }), {"late_views = 10", "views = 9"});
  check_contains(error([](auto& x) { x.views = 10; }), {"flips - late_flips = 1"});
  check_contains(error([](auto& x) { x.outlier_fraction = 1; }), {"outlier_fraction = 1", "[0, 1)"});
  check_contains(error([](auto& x) { x.outlier_fraction = NAN; }), {"outlier_fraction"});
  check_contains(error([](auto& x) { x.outlier_scale = 0.5; }), {"outlier_scale = 0.5", "[1, 20]"});
  check_contains(error([](auto& x) { x.outlier_scale = 21; }), {"outlier_scale = 21"});
  check_contains(error([](auto& x) { x.noise = static_cast<RotationNoise>(7); }), {"noise = 7", "gaussian or heavy"});
}

TEST_CASE("III-B training directions: 28 on the half-sphere, neighbours 26-32 degrees apart") {
  const auto d = training_view_directions();
  REQUIRE(d.size() == 28);
  for (std::size_t i = 0; i < d.size(); ++i) {
    CHECK(d[i].norm() == doctest::Approx(1).epsilon(1e-15));
    CHECK(d[i].z() >= 0);
    double nearest = 180;
    for (std::size_t j = 0; j < d.size(); ++j)
      if (j != i) nearest = std::min(nearest, std::acos(std::clamp(d[i].dot(d[j]), -1.0, 1.0)) / kDeg);
    CHECK(nearest >= 26);
    CHECK(nearest <= 32);
  }
  CHECK(d[0].z() == 1);
}

TEST_CASE("III-B confusion t(d): the documented formula, peaked on the nearest directions") {
  const auto dirs = training_view_directions();
  const auto reference = [&](const ViewExperimentOptions& o, const Eigen::Vector3d& d) {
    // acos here, atan2 in the library.
    const double s = o.view_sigma_deg * kDeg, beta = o.symmetry_confusion;
    std::vector<double> u(dirs.size());
    double sum = 0;
    for (std::size_t k = 0; k < dirs.size(); ++k) {
      const double theta = std::acos(std::clamp(d.dot(dirs[k]), -1.0, 1.0));
      const double phi = std::abs(std::acos(d.z()) - std::acos(dirs[k].z()));
      u[k] = (1 - beta) * std::exp(-theta * theta / (2 * s * s)) + beta * std::exp(-phi * phi / (2 * s * s));
      sum += u[k];
    }
    for (double& v : u) v /= sum;
    return u;
  };
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uniform(0, 1);
  for (const ViewObject object : {ViewObject::bunny, ViewObject::mug}) {
    const ViewExperimentOptions o = paper_view_options(object);
    for (int trial = 0; trial < 50; ++trial) {
      const double z = uniform(rng), a = 2 * kPi * uniform(rng), r = std::sqrt(1 - z * z);
      const Eigen::Vector3d d(r * std::cos(a), r * std::sin(a), z);
      const auto t = view_confusion(o, d), ref = reference(o, d);
      double sum = 0;
      for (std::size_t k = 0; k < t.size(); ++k) {
        CHECK(t[k] == doctest::Approx(ref[k]).epsilon(1e-7).scale(1e-12));
        sum += t[k];
      }
      CHECK(sum == doctest::Approx(1).epsilon(1e-14));
      if (object == ViewObject::bunny) {
        // The peak is the nearest training direction.
        std::size_t nearest = 0;
        for (std::size_t k = 1; k < dirs.size(); ++k)
          if (d.dot(dirs[k]) > d.dot(dirs[nearest])) nearest = k;
        CHECK(std::max_element(t.begin(), t.end()) - t.begin() == static_cast<std::ptrdiff_t>(nearest));
      }
    }
  }
  // From the pole the two objects agree (phi_k = theta_k) and every ring is uniform.
  const auto bunny = view_confusion(paper_view_options(ViewObject::bunny), Eigen::Vector3d::UnitZ());
  const auto mug = view_confusion(paper_view_options(ViewObject::mug), Eigen::Vector3d::UnitZ());
  for (std::size_t k = 0; k < 28; ++k) CHECK(bunny[k] == doctest::Approx(mug[k]).epsilon(1e-12));
  for (std::size_t k = 2; k < 7; ++k) CHECK(bunny[k] == doctest::Approx(bunny[1]).epsilon(1e-12));
  // From training direction 16 (polar 81 degrees): the mug confuses it with the far side of its ring.
  const Eigen::Vector3d d16 = dirs[16];
  const std::size_t opposite = 16 + 6;  // 180 degrees round the 12-direction ring
  const auto b16 = view_confusion(paper_view_options(ViewObject::bunny), d16);
  const auto m16 = view_confusion(paper_view_options(ViewObject::mug), d16);
  CHECK(b16[opposite] < 1e-20);
  CHECK(m16[opposite] > 0.02);
  CHECK(m16[16] == *std::max_element(m16.begin(), m16.end()));
}

TEST_CASE("III-B sequences: non-training views, cameras looking at the object from d") {
  ViewExperimentOptions o = paper_view_options(ViewObject::mug);
  o.seed = 4;
  const ViewExperiment e = generate_view_experiment(o);
  REQUIRE(e.sequences.size() == 20);
  const auto& dirs = e.training_directions;
  std::set<double> truths;
  for (const auto& s : e.sequences) {
    REQUIRE(s.size() == 20);
    truths.insert(s.truth.w);
    CHECK(std::abs(s.truth.norm() - 1) < 1e-14);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const Eigen::Vector3d& d = s.directions[i];
      CHECK(d.norm() == doctest::Approx(1).epsilon(1e-14));
      CHECK(d.z() >= 0);
      double best = -2;
      std::size_t nearest = 0;
      for (std::size_t k = 0; k < dirs.size(); ++k) {
        if (d.dot(dirs[k]) > best) best = d.dot(dirs[k]), nearest = k;
        CHECK(std::acos(std::min(1.0, d.dot(dirs[k]))) >= 2 * kDeg);  // not a training view
      }
      CHECK(s.nearest[i] == nearest);
      // The camera's optical axis +z points at the object: c = -R_cam e_z = R_q d.
      CHECK((direction_to_camera(s.cameras[i]) - s.truth.rotate(d)).norm() < 1e-12);
      double sum = 0;
      for (std::size_t k = 0; k < dirs.size(); ++k) {
        const double p = s.probabilities[i * dirs.size() + k];
        CHECK(p >= 0);
        CHECK((p == 0 || p >= o.probability_floor));
        sum += p;
      }
      CHECK(sum == doctest::Approx(1).epsilon(1e-14));
    }
  }
  CHECK(truths.size() == 20);  // one truth per sequence
  // The view model accepts every view (D, unit cameras, probabilities summing to 1).
  ViewModelOptions model_options;
  model_options.directions = dirs;
  model_options.view_kappa = -120;
  const ViewClassificationModel model(model_options);
  const auto& s = e.sequences[0];
  for (std::size_t i = 0; i < s.size(); ++i) {
    const BinghamMixture m = model.measurement_mixture(
        s.cameras[i], std::span<const double>(s.probabilities).subspan(i * dirs.size(), dirs.size()));
    CHECK(m.size() >= 1);
  }
}

TEST_CASE("III-B classifier calibration: E[p] = t(d), argmax statistics match an independent Dirichlet") {
  // 400 sequences x 50 views = 20,000 views per object.
  for (const ViewObject object : {ViewObject::bunny, ViewObject::mug}) {
    CAPTURE(object_name(object));
    ViewExperimentOptions o = paper_view_options(object);
    o.sequences = 400;
    o.views = 50;
    o.seed = 21;
    const ViewExperiment e = generate_view_experiment(o);
    const std::size_t D = e.training_directions.size();
    const double N = static_cast<double>(o.sequences * o.views);

    // (1) Mean calibration: per component, the mean of p_k - t_k(d) is 0 within 4.5 standard errors
    // (sample sd of the differences / sqrt(N)); also in the frame of the nearest direction.
    std::vector<double> sum(D, 0), sum_sq(D, 0);
    double diff_nearest = 0, diff_nearest_sq = 0;
    // (2) Argmax == nearest, E[p_nearest], and the same from <random>'s gamma on the same t(d).
    std::mt19937_64 rng(99);
    double argmax_hits = 0, p_nearest = 0, ref_argmax_hits = 0, ref_p_nearest = 0, far_mass = 0, top3 = 0;
    std::vector<double> g(D);
    for (const auto& s : e.sequences) {
      for (std::size_t i = 0; i < s.size(); ++i) {
        const auto t = view_confusion(o, s.directions[i]);
        const double* p = &s.probabilities[i * D];
        for (std::size_t k = 0; k < D; ++k) {
          sum[k] += p[k] - t[k];
          sum_sq[k] += (p[k] - t[k]) * (p[k] - t[k]);
        }
        const std::size_t n = s.nearest[i];
        diff_nearest += p[n] - t[n];
        diff_nearest_sq += (p[n] - t[n]) * (p[n] - t[n]);
        const std::size_t arg = static_cast<std::size_t>(std::max_element(p, p + D) - p);
        argmax_hits += arg == n;
        p_nearest += p[n];
        // Mass on directions more than 60 degrees away (the mug's confusion about its axis).
        for (std::size_t k = 0; k < D; ++k)
          if (s.directions[i].dot(e.training_directions[k]) < 0.5) far_mass += p[k];
        // Among the three nearest?
        std::vector<std::size_t> order(D);
        for (std::size_t k = 0; k < D; ++k) order[k] = k;
        std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
          return s.directions[i].dot(e.training_directions[a]) > s.directions[i].dot(e.training_directions[b]);
        });
        top3 += arg == order[0] || arg == order[1] || arg == order[2];

        double total = 0;
        for (std::size_t k = 0; k < D; ++k) {
          // Dirichlet(c t) from std::gamma_distribution (shape c t_k > 0; tiny shapes give 0).
          const double shape = o.concentration * t[k];
          g[k] = shape > 0 ? std::gamma_distribution<double>(shape, 1.0)(rng) : 0.0;
          total += g[k];
        }
        const std::size_t ref_arg = static_cast<std::size_t>(std::max_element(g.begin(), g.end()) - g.begin());
        ref_argmax_hits += ref_arg == n;
        ref_p_nearest += g[n] / total;
      }
    }
    for (std::size_t k = 0; k < D; ++k) {
      const double mean = sum[k] / N, sd = std::sqrt(std::max(0.0, sum_sq[k] / N - mean * mean));
      CHECK(std::abs(mean) <= 4.5 * sd / std::sqrt(N) + 1e-12);
    }
    {
      const double mean = diff_nearest / N, sd = std::sqrt(diff_nearest_sq / N - mean * mean);
      CHECK(std::abs(mean) <= 4.5 * sd / std::sqrt(N));
    }
    const double f = argmax_hits / N, f_ref = ref_argmax_hits / N;
    CHECK(std::abs(f - f_ref) <= 4 * std::sqrt(2 * f_ref * (1 - f_ref) / N));
    // p_nearest is in [0, 1]: its sd is at most 1/2, so the two means agree within 4 sqrt(2 / (4 N)).
    CHECK(std::abs(p_nearest / N - ref_p_nearest / N) <= 4 * std::sqrt(2 / (4 * N)));
    MESSAGE(object_name(object) << ": argmax = nearest in " << f << " (independent Dirichlet: " << f_ref
                                << "), argmax among the 3 nearest in " << top3 / N << ", E[p_nearest] = " << p_nearest / N
                                << " (independent: " << ref_p_nearest / N << "), mean mass beyond 60 degrees = " << far_mass / N);
    // The peak is on the nearest training views (the header states the measured values: bunny 0.90 and
    // 0.999, mug 0.43 and 0.59); the mug spreads 40% of its mass round its axis.
    if (object == ViewObject::bunny) {
      CHECK(f > 0.85);
      CHECK(top3 / N > 0.99);
      CHECK(far_mass / N < 1e-3);
    } else {
      CHECK(f > 0.38);
      CHECK(top3 / N > 0.53);
      CHECK(far_mass / N > 0.35);
    }
  }
}

TEST_CASE("III-B generator: deterministic in the seed, options validated by name") {
  ViewExperimentOptions o = paper_view_options(ViewObject::bunny);
  o.sequences = 3;
  o.views = 5;
  o.seed = 8;
  const ViewExperiment a = generate_view_experiment(o), b = generate_view_experiment(o);
  for (std::size_t s = 0; s < 3; ++s) {
    CHECK(same_bits(a.sequences[s].truth, b.sequences[s].truth));
    for (std::size_t i = 0; i < 5; ++i) CHECK(same_bits(a.sequences[s].cameras[i], b.sequences[s].cameras[i]));
    for (std::size_t k = 0; k < a.sequences[s].probabilities.size(); ++k)
      CHECK(same_bits(a.sequences[s].probabilities[k], b.sequences[s].probabilities[k]));
  }
  o.seed = 9;
  const ViewExperiment c = generate_view_experiment(o);
  CHECK_FALSE(same_bits(a.sequences[0].truth, c.sequences[0].truth));
  CHECK(a.sequences[0].probabilities != c.sequences[0].probabilities);
  // A sequence does not depend on how many sequences follow it (its own stream).
  o.seed = 8;
  o.sequences = 1;
  const ViewExperiment d = generate_view_experiment(o);
  CHECK(same_bits(d.sequences[0].cameras[4], a.sequences[0].cameras[4]));

  const auto error = [](auto change) {
    ViewExperimentOptions bad = paper_view_options(ViewObject::mug);
    change(bad);
    CHECK_FALSE(bad.IsValid());
    return invalid_argument_of([&] { generate_view_experiment(bad); });
  };
  check_contains(error([](auto& x) { x.sequences = 0; }), {"sequences = 0"});
  check_contains(error([](auto& x) { x.views = 0; }), {"views = 0"});
  check_contains(error([](auto& x) { x.view_sigma_deg = 0; }), {"view_sigma_deg = 0"});
  check_contains(error([](auto& x) { x.symmetry_confusion = 1.5; }), {"symmetry_confusion = 1.5", "[0, 1]"});
  check_contains(error([](auto& x) { x.symmetry_axis = Eigen::Vector3d(0, NAN, 1); }), {"symmetry_axis"});
  check_contains(error([](auto& x) { x.concentration = 0; }), {"concentration = 0"});
  check_contains(error([](auto& x) { x.min_training_separation_deg = 20; }), {"min_training_separation_deg = 20"});
  check_contains(error([](auto& x) { x.probability_floor = 0.5; }), {"probability_floor = 0.5"});
}

// ---------------------------------------------------------------------------------------------------
// Mixture JSON

namespace {

BinghamMixture random_mixture(std::mt19937_64& rng, std::size_t n) {
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> w(n);
  std::vector<Bingham> c;
  for (std::size_t i = 0; i < n; ++i) {
    w[i] = std::pow(u(rng), 3);
    const Eigen::Vector3d k(-200 * u(rng), -50 * u(rng), i % 3 == 0 ? 0.0 : -5 * u(rng));
    c.emplace_back(k, bmm::test::random_basis(rng));
  }
  if (n > 3) w[1] = 0;  // a zero weight is a weight
  return BinghamMixture::from_unnormalized(w, c);
}

// The io::Error of parsing `text` as mixture JSON; a failed check at the caller's line if there is none.
std::string io_error_of(const std::string& text, bmm::test::CallSite where = {__builtin_FILE(), __builtin_LINE()}) {
  INFO("parsing: " << text);
  return bmm::test::error_of<io::Error>([&] { io::parse_mixture_json(text, "M.json"); }, where);
}

}  // namespace

TEST_CASE("mixture JSON: write, read, write is exact, weights bit for bit") {
  std::mt19937_64 rng(17);
  int moved = 0, fallback = 0, max_ulps = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const std::size_t n = 1 + static_cast<std::size_t>(trial % 30);
    const BinghamMixture m = random_mixture(rng, n);
    const std::string text = io::format_mixture_json(m);
    const BinghamMixture r = io::parse_mixture_json(text, "M.json");
    REQUIRE(r.size() == m.size());
    const std::vector<double> written = io::exact_sum_weights(m.weights());
    double sum = 0;
    for (double w : written) sum += w;
    CHECK(sum == 1.0);  // exactly
    const std::size_t largest = static_cast<std::size_t>(std::max_element(m.weights().begin(), m.weights().end()) - m.weights().begin());
    std::size_t last_nonzero = n - 1;
    while (m.weight(last_nonzero) == 0) --last_nonzero;
    int changed = 0;
    for (std::size_t i = 0; i < n; ++i) {
      CHECK(same_bits(r.weight(i), written[i]));
      if (!same_bits(written[i], m.weight(i))) {
        ++changed;
        if (i == largest) {  // by a few ulps
          double x = m.weight(i);
          int ulps = 0;
          while (x != written[i] && ulps < 1000) x = std::nextafter(x, written[i]), ++ulps;
          max_ulps = std::max(max_ulps, ulps);
        } else {  // the fallback: the last non-zero weight, by at most the sum's rounding error
          CHECK(i == last_nonzero);
          CHECK(std::abs(written[i] - m.weight(i)) <= static_cast<double>(n) * 0x1p-52);
          ++fallback;
        }
      }
      for (int k = 0; k < 3; ++k) CHECK(same_bits(r.component(i).kappa()[k], m.component(i).kappa()[k]));
      for (int k = 0; k < 16; ++k) CHECK(same_bits(r.component(i).basis()(k), m.component(i).basis()(k)));
    }
    CHECK(changed <= 1);
    moved += changed;
    CHECK(io::format_mixture_json(r) == text);
  }
  MESSAGE("one weight moved in " << moved << " of 2000 mixtures (" << fallback << " by the fallback); the largest by at most "
                                 << max_ulps << " ulps");
  CHECK(max_ulps <= 64);
  // A measurement model's mixture (5 components with a uniform one) round-trips too.
  const SymmetricMeasurementModel model;
  const BinghamMixture z = model.measurement_mixture(Quaternion(0.5, 0.5, -0.5, 0.5));
  const std::string text = io::format_mixture_json(z);
  CHECK(io::format_mixture_json(io::parse_mixture_json(text)) == text);
}

TEST_CASE("mixture JSON: the documented layout, files") {
  const std::string text = R"({"components": [
    {"weight": 0.25, "kappa": [-10, -5, -1], "V": [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 0, 0, 0]], "note": "x"},
    {"weight": 0.75, "kappa": [0, 0, 0], "V": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}], "extra": 1})";
  const BinghamMixture m = io::parse_mixture_json(text);
  REQUIRE(m.size() == 2);
  CHECK(m.weight(0) == 0.25);
  CHECK(m.weight(1) == 0.75);
  CHECK(m.component(0).kappa()[0] == -10);
  CHECK(m.component(0).mode()[0] == 1);  // v4 = (1, 0, 0, 0) is the mode
  const auto j = nlohmann::json::parse(io::format_mixture_json(m));
  CHECK(j["components"][0]["weight"] == 0.25);
  CHECK(j["components"][0]["V"][3] == nlohmann::json::array({1.0, 0.0, 0.0, 0.0}));

  const TempDir dir;
  const auto path = dir.path / "m.json";
  io::write_mixture_json(path, m);
  CHECK(io::format_mixture_json(io::read_mixture_json(path)) == io::format_mixture_json(m));
  try {
    io::read_mixture_json(dir.path / "missing.json");
    FAIL_CHECK("no exception");
  } catch (const io::Error& e) {
    check_contains(e.what(), {"missing.json", "cannot open"});
  }
}

TEST_CASE("mixture JSON: each malformed input names the source, the component and the field") {
  const std::string V = "[[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 0, 0, 0]]";
  const auto comp = [&](const std::string& weight, const std::string& kappa = "[-3, -2, -1]", const std::string& v = "") {
    return R"({"weight": )" + weight + R"(, "kappa": )" + kappa + R"(, "V": )" + (v.empty() ? V : v) + "}";
  };
  const auto mix = [](std::initializer_list<std::string> c) {
    std::string s = R"({"components": [)";
    bool first = true;
    for (const auto& x : c) s += (first ? "" : ", ") + x, first = false;
    return s + "]}";
  };
  check_contains(io_error_of(""), {"M.json: ", "parse error", "line 1"});
  check_contains(io_error_of("{\"components\": [\n{\"weight\": 1,,}]}"), {"M.json: ", "parse error at line 2"});
  check_contains(io_error_of("[1]"), {"M.json: ", "expected a JSON object", "got an array"});
  check_contains(io_error_of("{}"), {"M.json: ", "missing field \"components\""});
  check_contains(io_error_of(R"({"components": {}})"), {"field \"components\" must be an array", "got an object"});
  check_contains(io_error_of(R"({"components": []})"), {"field \"components\" is empty"});
  check_contains(io_error_of(mix({comp("1"), "3"})), {"M.json: components[1] must be an object", "got a number"});
  check_contains(io_error_of(mix({R"({"kappa": [-1, -1, -1], "V": )" + V + "}"})),
                 {"M.json: components[0]: missing field \"weight\""});
  check_contains(io_error_of(mix({comp("\"half\"")})), {"components[0]: field \"weight\" must be a number, got a string"});
  check_contains(io_error_of(mix({comp("1.5"), comp("-0.5")})), {"components[1]: field \"weight\" is -0.5", ">= 0"});
  check_contains(io_error_of(mix({comp("0.5"), comp("0.5", "[-1, -2]")})),
                 {"M.json: components[1]: field \"kappa\" must be an array of 3 numbers, got 2"});
  check_contains(io_error_of(mix({comp("1", "[-1, -2, -3]", "[[0, 1, 0, 0], [0, 0, 1.3, 0], [0, 0, 0, 1], [1, 0, 0, 0]]")})),
                 {"M.json: components[0]: V[1] has norm 1.3"});
  check_contains(io_error_of(mix({comp("1", "[-1, -2, 3]")})), {"M.json: components[0]: ", "<= 0"});
  check_contains(io_error_of(mix({comp("0.5"), comp("0.4")})),
                 {"M.json: field \"weight\": the weights of the 2 components sum to 0.9", "expected 1 within 1e-09"});
  check_contains(io_error_of(mix({comp("1e400")})), {"M.json: ", "number out of range"});
  // Within the tolerance: accepted and divided by the sum.
  const BinghamMixture near = io::parse_mixture_json(mix({comp("0.5"), comp("0.5000000001")}));
  CHECK(near.weight(0) + near.weight(1) == doctest::Approx(1).epsilon(1e-15));
  CHECK_THROWS_AS(io::format_mixture_json(BinghamMixture()), std::invalid_argument);
  CHECK_THROWS_AS(io::exact_sum_weights(std::vector<double>{0.5, 0.6}), std::invalid_argument);
}
