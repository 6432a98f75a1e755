// Measurement models (paper eqs. 8-11, 15-17, III-A p_S, III-B views): each measurement mixture over q
// is checked against the likelihood written down independently — the noise density evaluated at the
// noise that would explain the measurement (z o q*, z o s* o q*), with the normalizers from closed
// forms, or for the view model the angle between R_q d and c — at seeded random orientations.
#include "bmm/models/measurement_models.hpp"

#include "error_of.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

using namespace bmm;

namespace {

constexpr double kTwoPiSquared = 2 * std::numbers::pi * std::numbers::pi;

// log 1F1(a; b; x) for x >= 0 by its series (all terms positive: no cancellation), rescaled as it
// grows so that x = 900 (terms ~e^900) does not overflow.
double log_hyp1f1_positive(double a, double b, double x) {
  double term = 1, sum = 1, log_scale = 0;
  for (int n = 0; n < 20000; ++n) {
    term *= (a + n) / (b + n) * x / (n + 1);
    sum += term;
    if (sum > 1e250) {
      term *= 1e-250;
      sum *= 1e-250;
      log_scale += 250 * std::log(10.0);
    }
    if (term < 1e-18 * sum) break;
  }
  return log_scale + std::log(sum);
}

// log F(k, k, k) = log(2 pi^2 1F1(3/2; 2; k)) = log(2 pi^2) + k + log 1F1(1/2; 2; -k) (Kummer), k <= 0.
double log_F_isotropic(double k) { return std::log(kTwoPiSquared) + k + log_hyp1f1_positive(0.5, 2, -k); }
// log F(-a, -a, 0) = log(2 pi^2 (1 - e^-a) / a).
double log_F_circle(double a) { return std::log(kTwoPiSquared * -std::expm1(-a) / a); }

using test::random_rotation;

Eigen::Vector3d random_direction(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// The noise Bingham of eqs. 15-16 by hand: B(w) = exp(kappa (x^2 + y^2 + z^2)) / F = exp(kappa (1 - w^2)) / F.
double log_gaussian_noise(const Quaternion& w, double kappa) {
  return kappa * (w.x * w.x + w.y * w.y + w.z * w.z) - log_F_isotropic(kappa);
}

double log_sum_exp(const std::vector<double>& terms) {
  double top = -INFINITY;
  for (const double t : terms) top = std::max(top, t);
  double sum = 0;
  for (const double t : terms) sum += std::exp(t - top);
  return top + std::log(sum);
}

// Rotation about a unit axis by `angle` radians.
Quaternion axis_angle(const Eigen::Vector3d& axis, double angle) {
  const double s = std::sin(angle / 2);
  return {std::cos(angle / 2), s * axis.x(), s * axis.y(), s * axis.z()};
}

}  // namespace

TEST_CASE("the test's closed-form normalizers reproduce the reference values") {
  // bingham-math.md: F(-1,-1,-1) = 9.644862993..., F(-100,-100,-100) = 0.0112217945768497714.
  CHECK(std::exp(log_F_isotropic(-1)) == doctest::Approx(9.644862993).epsilon(1e-9));
  CHECK(std::exp(log_F_isotropic(-100)) == doctest::Approx(0.0112217945768497714).epsilon(1e-13));
  CHECK(std::exp(log_F_isotropic(-900)) == doctest::Approx(4.128131829e-4).epsilon(1e-9));
}

TEST_CASE("left-noise inversion: the mixture over q equals the noise mixture at z o q* (eqs. 8-11)") {
  std::mt19937_64 rng(101);
  const BinghamMixture noise({0.5, 0.3, 0.2}, {Bingham({-40, -12, -3}, test::random_basis(rng)),
                                               Bingham({-200, -5, 0}, test::random_basis(rng)), Bingham::uniform()});
  for (int trial = 0; trial < 5; ++trial) {
    const Quaternion z = random_rotation(rng);
    const BinghamMixture m = left_noise_likelihood(noise, z);
    REQUIRE(m.size() == 3);
    for (int i = 0; i < 200; ++i) {
      const Quaternion q = random_rotation(rng);
      CHECK(std::abs(m.log_density(q) - noise.log_density(z * q.conjugate())) < 1e-11);
    }
    // Same concentrations, same normalizers, same weights.
    for (std::size_t j = 0; j < 3; ++j) {
      CHECK(m.weight(j) == doctest::Approx(noise.weight(j)).epsilon(1e-15));
      CHECK((m.component(j).kappa() - noise.component(j).kappa()).norm() == 0.0);
    }
  }
}

TEST_CASE("p_G: the likelihood of z = w o q as a function of q, mode at q = z") {
  std::mt19937_64 rng(7);
  for (const double kappa : {-27.0, -60.0, -240.0, -900.0}) {
    GaussianModelOptions options;
    options.kappa = kappa;
    options.alpha = {0.9, 0.1};
    const GaussianMeasurementModel model(options);
    CHECK(model.component_count() == 2);
    for (int trial = 0; trial < 4; ++trial) {
      const Quaternion z = random_rotation(rng);
      const BinghamMixture m = model.measurement_mixture(z);
      REQUIRE(m.size() == model.component_count());
      // Eq. 17 by hand at w = z o q*: alpha1 B(w; K, V) + alpha2 / (2 pi^2).
      for (int i = 0; i < 300; ++i) {
        // Half the points near z (where the noise term dominates), half anywhere.
        const Quaternion q = i % 2 ? random_rotation(rng)
                                   : axis_angle(random_direction(rng), 0.3 * (i % 7) / 7.0) * z;
        const Quaternion w = z * q.conjugate();
        const double expected =
            log_sum_exp({std::log(0.9) + log_gaussian_noise(w, kappa), std::log(0.1) - std::log(kTwoPiSquared)});
        CHECK(std::abs(m.log_density(q) - expected) < 1e-10);
      }
      // Mode: the noise component's v4 is +-z, and z beats every nearby orientation.
      const Quaternion mode = m.component(0).mode_quaternion();
      CHECK(std::abs(std::abs(mode.dot(z)) - 1) < 1e-14);
      for (int i = 0; i < 50; ++i) {
        const Quaternion q = axis_angle(random_direction(rng), 1e-3) * z;
        CHECK(m.log_density(q) < m.log_density(z));
      }
    }
  }
}

TEST_CASE("p_G noise mixture is eq. 17 at q = identity") {
  const GaussianMeasurementModel model;  // defaults: kappa -60, alpha (.95, .05)
  std::mt19937_64 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Quaternion w = random_rotation(rng);
    const double expected =
        log_sum_exp({std::log(0.95) + log_gaussian_noise(w, -60), std::log(0.05) - std::log(kTwoPiSquared)});
    CHECK(std::abs(model.noise().log_density(w) - expected) < 1e-11);
  }
  CHECK(model.noise().component(0).mode_quaternion() == Quaternion{1, 0, 0, 0});
}

TEST_CASE("rotation_group: n rotations about the axis in the paper's order") {
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const auto g4 = rotation_group(z, 4);
  REQUIRE(g4.size() == 4);
  const double c = std::sqrt(0.5);
  // 0, +90, -90, 180 degrees about z.
  CHECK(g4[0] == Quaternion{1, 0, 0, 0});
  CHECK(std::abs(g4[1].w - c) < 2e-16);
  CHECK(std::abs(g4[1].z - c) < 2e-16);
  CHECK(std::abs(g4[2].w - c) < 2e-16);
  CHECK(std::abs(g4[2].z + c) < 2e-16);
  CHECK(g4[3] == Quaternion{0, 0, 0, 1});
  // +90 about z takes x to y (right-hand rule).
  CHECK((g4[1].rotate(Eigen::Vector3d::UnitX()) - Eigen::Vector3d::UnitY()).norm() < 1e-15);

  std::mt19937_64 rng(5);
  for (int n = 1; n <= 9; ++n) {
    const Eigen::Vector3d axis = random_direction(rng);
    const auto g = rotation_group(2.5 * axis, n);  // any non-zero length
    REQUIRE(g.size() == static_cast<std::size_t>(n));
    // Element k turns a vector perpendicular to the axis by the expected signed angle: 0, +1, -1, +2, ...
    const Eigen::Vector3d u = axis.cross(Eigen::Vector3d::UnitX()).normalized();
    for (std::size_t k = 0; k < g.size(); ++k) {
      const int step = static_cast<int>((k + 1) / 2) * (k % 2 == 1 ? 1 : -1);
      const double expected = 2 * std::numbers::pi * step / n;
      const Eigen::Vector3d r = g[k].rotate(u);
      const double angle = std::atan2(axis.dot(u.cross(r)), u.dot(r));
      CHECK(std::abs(std::remainder(angle - expected, 2 * std::numbers::pi)) < 1e-14);
      CHECK((g[k].rotate(axis) - axis).norm() < 1e-15);
    }
    // It is a group: SymmetricModelOptions accepts it.
    SymmetricModelOptions options;
    options.symmetry_group = g;
    options.alpha.assign(n + 1, 1.0 / (n + 1));
    CHECK_MESSAGE(options.validate().empty(), options.validate());
  }
}

TEST_CASE("p_S: the likelihood of z = w o q o s, summed over the group") {
  std::mt19937_64 rng(11);
  // A non-axis-aligned symmetry axis, so that nothing works by accident of coordinates.
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  SymmetricModelOptions options;
  options.kappa = -120;
  options.symmetry_group = rotation_group(axis, 4);
  // Distinct weights, so that pairing alpha_j with s_j rather than with s_j^-1 (+90 vs -90) would show.
  options.alpha = {0.4, 0.25, 0.15, 0.1, 0.1};
  const SymmetricMeasurementModel model(options);
  CHECK(model.component_count() == 5);
  for (int trial = 0; trial < 5; ++trial) {
    const Quaternion z = random_rotation(rng);
    const BinghamMixture m = model.measurement_mixture(z);
    REQUIRE(m.size() == 5);
    for (int i = 0; i < 300; ++i) {
      const Quaternion q = i % 2 ? random_rotation(rng)
                                 : axis_angle(random_direction(rng), 0.2) * z * options.symmetry_group[i % 4].conjugate();
      std::vector<double> terms;
      for (std::size_t j = 0; j < 4; ++j) {
        const Quaternion w = z * options.symmetry_group[j].conjugate() * q.conjugate();  // w = z o s^-1 o q^-1
        terms.push_back(std::log(options.alpha[j]) + log_gaussian_noise(w, options.kappa));
      }
      terms.push_back(std::log(options.alpha[4]) - std::log(kTwoPiSquared));
      CHECK(std::abs(m.log_density(q) - log_sum_exp(terms)) < 1e-10);
    }
    // Component j peaks where the measurement is explained by s_j: q = z o s_j*.
    for (std::size_t j = 0; j < 4; ++j) {
      const Quaternion mode = z * options.symmetry_group[j].conjugate();
      CHECK(std::abs(std::abs(m.component(j).mode_quaternion().dot(mode)) - 1) < 1e-14);
    }
  }
  // A true orientation q seen as z = q o s_k: component k's mode is q itself.
  const Quaternion q_true = random_rotation(rng);
  for (std::size_t k = 0; k < 4; ++k) {
    const BinghamMixture m = model.measurement_mixture(q_true * options.symmetry_group[k]);
    CHECK(angular_distance_deg(m.component(k).mode_quaternion(), q_true) < 1e-6);
  }
}

TEST_CASE("p_S with equal symmetric weights is invariant under q -> q o s, s in the group, unequal is not") {
  std::mt19937_64 rng(13);
  for (const int folds : {2, 3, 4, 6}) {
    const auto group = rotation_group(random_direction(rng), folds);
    SymmetricModelOptions options;
    options.kappa = -60;
    options.symmetry_group = group;
    options.alpha.assign(folds, 0.9 / folds);
    options.alpha.push_back(0.1);
    const SymmetricMeasurementModel equal(options);
    options.alpha.assign(folds, 0.1 / (folds - 1));
    options.alpha[0] = 0.8;
    options.alpha.push_back(0.1);  // 0.8 + 0.1 + 0.1 = 1
    const SymmetricMeasurementModel unequal(options);
    const Quaternion z = random_rotation(rng);
    const BinghamMixture me = equal.measurement_mixture(z), mu = unequal.measurement_mixture(z);
    double largest_unequal_change = 0;
    for (int i = 0; i < 100; ++i) {
      // Near a mode, where the symmetric components differ most.
      const Quaternion q = axis_angle(random_direction(rng), 0.1) * z;
      for (const Quaternion& s : group) {
        CHECK(std::abs(me.log_density(q * s) - me.log_density(q)) < 1e-10);
        largest_unequal_change = std::max(largest_unequal_change, std::abs(mu.log_density(q * s) - mu.log_density(q)));
      }
    }
    CHECK(largest_unequal_change > 1.0);
  }
}

TEST_CASE("shortest_arc maps from onto to, is the smallest such rotation, and survives antiparallel pairs") {
  std::mt19937_64 rng(17);
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d from = random_direction(rng);
    Eigen::Vector3d to;
    switch (i % 6) {
      case 0: to = random_direction(rng); break;
      case 1: to = from; break;
      case 2: to = -from; break;
      case 3: to = (-from + 1e-9 * random_direction(rng)).normalized(); break;  // nearly antiparallel
      case 4: to = (-from + 1e-5 * random_direction(rng)).normalized(); break;
      default: to = (from + 1e-9 * random_direction(rng)).normalized(); break;  // nearly parallel
    }
    const Quaternion q = shortest_arc(from, to);
    CHECK(std::abs(q.norm() - 1) < 1e-15);
    CHECK(q.w >= 0);
    CHECK((q.rotate(from) - to).norm() < 2e-15);
    // The rotation angle is the angle between the vectors (atan2: accurate at both ends).
    const double angle = std::atan2(from.cross(to).norm(), from.dot(to));
    // (1e-13 < the 1e-9 by which the 180-degree turn misses for the nearly antiparallel pairs.)
    CHECK(std::abs(2 * std::atan2(Eigen::Vector3d(q.x, q.y, q.z).norm(), q.w) - angle) < 1e-13);
    if (i % 6 != 2) {
      // Unique shortest arc: axis along from x to.
      const Eigen::Vector3d axis = from.cross(to);
      if (axis.norm() > 1e-6) CHECK(Eigen::Vector3d(q.x, q.y, q.z).normalized().dot(axis.normalized()) > 1 - 1e-12);
    }
  }
}

TEST_CASE("direction_to_camera is minus the camera's z axis in the world") {
  std::mt19937_64 rng(19);
  for (int i = 0; i < 100; ++i) {
    const Quaternion cam = random_rotation(rng);
    // Eigen's own quaternion-to-matrix conversion as the independent reference.
    const Eigen::Vector3d expected = -cam.to_eigen().toRotationMatrix().col(2);
    CHECK((direction_to_camera(cam) - expected).norm() < 1e-15);
  }
  // A camera at identity looks along world +z, so it sits on the -z side: c = -e_z.
  CHECK((direction_to_camera(Quaternion{}) + Eigen::Vector3d::UnitZ()).norm() == 0.0);
}

TEST_CASE("view component: the great circle of q with R_q d = c, constant at the maximum, lower off it") {
  std::mt19937_64 rng(23);
  ViewModelOptions options;
  for (int i = 0; i < 28; ++i) options.directions.push_back(random_direction(rng));
  options.view_kappa = -27;
  const ViewClassificationModel model(options);
  const double log_F = log_F_circle(27);
  for (int trial = 0; trial < 40; ++trial) {
    Quaternion cam = random_rotation(rng);
    const std::size_t index = static_cast<std::size_t>(trial) % options.directions.size();
    const Eigen::Vector3d d = options.directions[index];
    // Special cases: the camera placed exactly at c = d and at c = -d.
    if (trial % 10 == 3) cam = shortest_arc(Eigen::Vector3d::UnitZ(), -d) * axis_angle(Eigen::Vector3d::UnitZ(), 0.7);
    if (trial % 10 == 7) cam = shortest_arc(Eigen::Vector3d::UnitZ(), d) * axis_angle(Eigen::Vector3d::UnitZ(), -1.1);
    const Eigen::Vector3d c = direction_to_camera(cam);
    if (trial % 10 == 3) CHECK((c - d).norm() < 1e-15);
    if (trial % 10 == 7) CHECK((c + d).norm() < 1e-15);

    const Bingham b = model.view_component(cam, index);
    CHECK(b.kappa() == Eigen::Vector3d(-27, -27, 0));
    CHECK(std::abs(b.log_normalizer() - log_F) < 1e-12);
    const Quaternion v4 = Quaternion::from_wxyz(b.basis().col(3));
    const Quaternion v3 = Quaternion::from_wxyz(b.basis().col(2));
    CHECK(std::abs(std::abs(v4.dot(shortest_arc(d, c))) - 1) < 1e-14);  // mode = the shortest arc q0
    for (int k = 0; k < 64; ++k) {
      const double t = 2 * std::numbers::pi * k / 64;
      const Quaternion q{std::cos(t) * v4.w + std::sin(t) * v3.w, std::cos(t) * v4.x + std::sin(t) * v3.x,
                         std::cos(t) * v4.y + std::sin(t) * v3.y, std::cos(t) * v4.z + std::sin(t) * v3.z};
      CHECK((q.rotate(d) - c).norm() < 1e-14);
      CHECK(std::abs(b.log_density(q) + log_F) < 1e-12);  // the maximum 1/F, all along the circle
      // Off the circle: any turn that moves R_q d away from c lowers the density.
      const Quaternion off = axis_angle(c.cross(random_direction(rng)).normalized(), 0.05) * q;
      CHECK(b.log_density(off) < b.log_density(q) - 1e-3);
      // A turn about c stays on the circle.
      CHECK(std::abs(b.log_density(axis_angle(c, 0.1 * k) * q) + log_F) < 1e-12);
    }
    // Everywhere: log B(q) = view_kappa (1 - (R_q d) . c) / 2 - log F (the density depends only on the
    // angle between R_q d and c; derived from q = q0 o r: (q . v4)^2 + (q . v3)^2 = (1 + cos) / 2).
    for (int i = 0; i < 100; ++i) {
      const Quaternion q = random_rotation(rng);
      CHECK(std::abs(b.log_density(q) - (-27 * (1 - q.rotate(d).dot(c)) / 2 - log_F)) < 1e-12);
    }
  }
}

TEST_CASE("view measurement mixture: p(D = d | f) weights, zero probabilities dropped, true q at the maximum") {
  std::mt19937_64 rng(29);
  ViewModelOptions options;
  for (int i = 0; i < 12; ++i) options.directions.push_back(random_direction(rng));
  options.view_kappa = -120;
  const ViewClassificationModel model(options);
  CHECK(model.component_count() == 12);
  const double log_F = log_F_circle(120);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 10; ++trial) {
    const Quaternion cam = random_rotation(rng);
    const Eigen::Vector3d c = direction_to_camera(cam);
    std::vector<double> p(12);
    double sum = 0;
    for (std::size_t d = 0; d < 12; ++d) sum += p[d] = d % 3 == 1 ? 0.0 : u(rng);
    for (double& x : p) x /= sum;
    const BinghamMixture m = model.measurement_mixture(cam, p);
    CHECK(m.size() == 8);  // the four zero-probability directions are left out
    for (int i = 0; i < 200; ++i) {
      const Quaternion q = random_rotation(rng);
      std::vector<double> terms;
      for (std::size_t d = 0; d < 12; ++d)
        if (p[d] > 0) terms.push_back(std::log(p[d]) - 120 * (1 - q.rotate(options.directions[d]).dot(c)) / 2 - log_F);
      CHECK(std::abs(m.log_density(q) - log_sum_exp(terms)) < 1e-11);
    }
  }
  // Conventions end to end: an object at q_true seen from its training direction d (camera placed on
  // R_true d, looking back at the object) gives a one-hot measurement whose density peaks at q_true.
  for (int trial = 0; trial < 12; ++trial) {
    const Quaternion q_true = random_rotation(rng);
    const std::size_t index = static_cast<std::size_t>(trial);
    const Eigen::Vector3d c = q_true.rotate(options.directions[index]);
    const Quaternion cam = shortest_arc(Eigen::Vector3d::UnitZ(), -c) * axis_angle(Eigen::Vector3d::UnitZ(), u(rng) * 6);
    std::vector<double> p(12, 0.0);
    p[index] = 1;
    const BinghamMixture m = model.measurement_mixture(cam, p);
    REQUIRE(m.size() == 1);
    CHECK(std::abs(m.log_density(q_true) + log_F) < 1e-11);
  }
}

TEST_CASE("probabilities within the tolerance are renormalized") {
  ViewModelOptions options;
  options.directions = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()};
  const ViewClassificationModel model(options);
  const double p[] = {0.5 + 4e-7, 0.5};
  const BinghamMixture m = model.measurement_mixture(Quaternion{}, p);
  CHECK(m.weight(0) + m.weight(1) == doctest::Approx(1.0).epsilon(1e-16));
  CHECK(m.weight(0) / m.weight(1) == doctest::Approx((0.5 + 4e-7) / 0.5).epsilon(1e-15));
}

TEST_CASE("bad options and measurements throw std::invalid_argument naming the problem") {
  const auto message = [](auto&& f, bmm::test::CallSite where = {__builtin_FILE(), __builtin_LINE()}) {
    return test::invalid_argument_of(f, where);
  };
  const auto contains = [](const std::string& text, const char* word) {
    CHECK_MESSAGE(text.find(word) != std::string::npos, "'" << std::string(word) << "' not in: " << text);
  };

  // p_G
  GaussianModelOptions g;
  g.kappa = 0;
  contains(message([&] { GaussianMeasurementModel m(g); }), "kappa = 0 must be < 0");
  g.kappa = NAN;
  contains(message([&] { GaussianMeasurementModel m(g); }), "kappa is nan");
  g.kappa = -2e12;
  contains(message([&] { GaussianMeasurementModel m(g); }), "below the supported range");
  g.kappa = -60;
  g.alpha = {0.9, 0.2};
  contains(message([&] { GaussianMeasurementModel m(g); }), "alpha sums to 1.1");
  g.alpha = {1.1, -0.1};
  contains(message([&] { GaussianMeasurementModel m(g); }), "alpha[1] = -0.1");
  CHECK(!g.IsValid());
  const GaussianMeasurementModel pg;
  contains(message([&] { pg.measurement_mixture(Quaternion{1, 1, 0, 0}); }), "measurement z (1, 1, 0, 0) has norm 1.41");
  contains(message([&] { pg.measurement_mixture(Quaternion{NAN, 0, 0, 0}); }), "expected a unit quaternion");
  contains(message([&] { gaussian_noise(1); }), "gaussian_noise: kappa = 1 must be < 0");
  contains(message([&] { left_noise_likelihood(pg.noise(), Quaternion{2, 0, 0, 0}); }), "has norm 2");

  // p_S
  SymmetricModelOptions s;
  CHECK(s.IsValid());
  s.alpha = {0.25, 0.22, 0.22, 0.22, 0.1};  // Table III's first vector as printed: sums to 1.01
  contains(message([&] { SymmetricMeasurementModel m(s); }), "alpha sums to 1.01");
  s.alpha = {0.5, 0.5};
  contains(message([&] { SymmetricMeasurementModel m(s); }), "alpha has 2 weights; expected 5");
  s.alpha = {0.45, 0.15, 0.15, 0.15, 0.1};
  s.symmetry_group = {};
  contains(message([&] { SymmetricMeasurementModel m(s); }), "symmetry_group: the group is empty");
  s.symmetry_group = {Quaternion{1, 0, 0, 0}, Quaternion{0, 0, 0, 1.1}};
  s.alpha = {0.45, 0.45, 0.1};
  contains(message([&] { SymmetricMeasurementModel m(s); }), "symmetry_group: element [1] = (0, 0, 0, 1.1) has norm 1.1");
  s.symmetry_group = {Quaternion{1, 0, 0, 0}, Quaternion{-1, 0, 0, 0}};
  contains(message([&] { SymmetricMeasurementModel m(s); }), "[0] and [1] are the same rotation");
  const double c = std::sqrt(0.5);
  s.symmetry_group = {Quaternion{1, 0, 0, 0}, Quaternion{c, 0, 0, c}};  // 0 and +90 only
  contains(message([&] { SymmetricMeasurementModel m(s); }), "not closed under the product: [1] o [1]");
  s.symmetry_group = {Quaternion{1, 0, 0, 0}, Quaternion{0, 0, 0, 1}};  // 0 and 180: a group
  CHECK(s.IsValid());
  s.kappa = 5;
  contains(message([&] { SymmetricMeasurementModel m(s); }), "kappa = 5 must be < 0");
  contains(message([&] { rotation_group(Eigen::Vector3d::UnitZ(), 0); }), "folds = 0 must be >= 1");
  contains(message([&] { rotation_group(Eigen::Vector3d::Zero(), 4); }), "must be finite and non-zero");
  const SymmetricMeasurementModel ps;
  contains(message([&] { ps.measurement_mixture(Quaternion{0.5, 0, 0, 0}); }), "has norm 0.5");

  // views
  ViewModelOptions v;
  contains(message([&] { ViewClassificationModel m(v); }), "no training directions");
  v.directions = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 2, 0)};
  contains(message([&] { ViewClassificationModel m(v); }), "direction 1 = (0, 2, 0) has norm 2");
  v.directions = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0)};
  v.view_kappa = 0;
  contains(message([&] { ViewClassificationModel m(v); }), "view_kappa = 0 must be < 0");
  v.view_kappa = -27;
  const ViewClassificationModel pv(v);
  const double three[] = {0.2, 0.3, 0.5};
  contains(message([&] { pv.measurement_mixture(Quaternion{}, three); }), "3 class probabilities for 2 training directions");
  const double negative[] = {1.5, -0.5};
  contains(message([&] { pv.measurement_mixture(Quaternion{}, negative); }), "probabilities[1] = -0.5 must be finite and >= 0");
  const double short_sum[] = {0.5, 0.4};
  contains(message([&] { pv.measurement_mixture(Quaternion{}, short_sum); }), "probabilities sums to 0.9");
  const double nan[] = {NAN, 1};
  contains(message([&] { pv.measurement_mixture(Quaternion{}, nan); }), "probabilities[0] = nan");
  const double zeros[] = {0, 0};
  contains(message([&] { pv.measurement_mixture(Quaternion{}, zeros); }), "sums to 0");
  const double ok[] = {0.5, 0.5};
  contains(message([&] { pv.measurement_mixture(Quaternion{0, 0, 3, 0}, ok); }), "camera orientation (0, 0, 3, 0) has norm 3");
}

TEST_CASE("options are normalized once at construction") {
  SymmetricModelOptions s;
  s.symmetry_group = {Quaternion{1 + 5e-7, 0, 0, 0}, Quaternion{0, 0, 0, 1 - 5e-7}};
  s.alpha = {0.6, 0.3, 0.1 + 5e-7};
  const SymmetricMeasurementModel m(s);
  for (const Quaternion& g : m.options().symmetry_group) CHECK(std::abs(g.norm() - 1) < 1e-15);
  double sum = 0;
  for (const double a : m.options().alpha) sum += a;
  CHECK(sum == doctest::Approx(1.0).epsilon(1e-15));
  ViewModelOptions v;
  v.directions = {Eigen::Vector3d(0, 0, 1 + 9e-7)};
  const ViewClassificationModel view(v);
  CHECK(std::abs(view.options().directions[0].norm() - 1) < 1e-15);
}

TEST_CASE("in-place measurement mixtures equal the returned ones, invalid input leaves `out` untouched") {
  const Quaternion z = Quaternion(0.3, -0.4, 0.5, 0.7).normalized();
  const Eigen::Vector4d x = Eigen::Vector4d(0.1, 0.9, -0.3, 0.2).normalized();
  BinghamMixture out;
  const GaussianMeasurementModel g;
  g.measurement_mixture(z, out);
  CHECK(out.log_density(x) == g.measurement_mixture(z).log_density(x));
  const SymmetricMeasurementModel s;
  s.measurement_mixture(z, out);
  CHECK(out.size() == s.component_count());
  CHECK(out.log_density(x) == s.measurement_mixture(z).log_density(x));
  ViewModelOptions vo;
  vo.directions = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 1).normalized()};
  const ViewClassificationModel v(vo);
  const std::vector<double> p = {0.7, 0.0, 0.3};
  v.measurement_mixture(z, p, out);
  CHECK(out.size() == 2);  // the zero-probability view drops out
  CHECK(out.log_density(x) == v.measurement_mixture(z, p).log_density(x));
  const double before = out.log_density(x);
  const std::vector<double> bad = {0.7, 0.7, -0.4};
  CHECK_THROWS_AS(v.measurement_mixture(z, bad, out), std::invalid_argument);
  CHECK_THROWS_AS(g.measurement_mixture(Quaternion(2, 0, 0, 0), out), std::invalid_argument);
  CHECK(out.log_density(x) == before);
}
