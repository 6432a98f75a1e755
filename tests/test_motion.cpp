// Prediction for a moving object (bmm/models/motion.hpp): the left-multiplication matrix against the
// Hamilton product, the exact rotation of a Bingham against its density, the composed second moment
// against a Monte-Carlo estimate with its standard error and against the isotropic closed form, and
// the limits and bad input.
#include "bmm/models/motion.hpp"

#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "error_of.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace bmm;
using bmm::test::check_contains;
using bmm::test::invalid_argument_of;
using bmm::test::random_basis;
using bmm::test::random_rotation;
using bmm::test::random_unit;

namespace {

// Monte-Carlo check of E[z z^T] for z = n o y: every entry of `expected` within 5 standard errors of
// the sample mean of z_i z_j (i.i.d. exact samples). 10 entries at 5 sigma: family-wise false-alarm
// probability below 1e-5.
void check_scatter_by_monte_carlo(const Bingham& noise, const Bingham& y_dist, const Quaternion& u,
                                  const Eigen::Matrix4d& expected, std::uint64_t seed) {
  constexpr std::size_t n = 200000;
  const QuaternionArray<double> ns = sample(noise, n, seed);
  const QuaternionArray<double> ys = sample(y_dist, n, seed + 1);
  Eigen::Matrix4d sum = Eigen::Matrix4d::Zero(), sum_sq = Eigen::Matrix4d::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector4d z = (ns[k] * u * ys[k]).wxyz();
    const Eigen::Matrix4d zz = z * z.transpose();
    sum += zz;
    sum_sq += zz.cwiseProduct(zz);
  }
  const Eigen::Matrix4d mean = sum / n;
  for (int i = 0; i < 4; ++i)
    for (int j = i; j < 4; ++j) {
      const double variance = sum_sq(i, j) / n - mean(i, j) * mean(i, j);
      const double standard_error = std::sqrt(variance / n);
      CAPTURE(i);
      CAPTURE(j);
      CHECK(std::abs(mean(i, j) - expected(i, j)) <= 5 * standard_error + 1e-15);
    }
}

}  // namespace

TEST_CASE("left_multiplication_matrix(q) x is the Hamilton product q o x") {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const Quaternion q = random_rotation(rng), x = random_rotation(rng);
    const Eigen::Vector4d expected = (q * x).wxyz();
    CHECK((left_multiplication_matrix(q) * x.wxyz() - expected).cwiseAbs().maxCoeff() <= 1e-15);
    const Eigen::Matrix4d L = left_multiplication_matrix(q);
    CHECK((L.transpose() * L - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff() <= 1e-15);
  }
}

TEST_CASE("rotated(b, u) is the distribution of u o x: its density at u o x is b's at x") {
  std::mt19937_64 rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    const Bingham b(Eigen::Vector3d(-900, -480, -27), random_basis(rng));
    const Quaternion u = random_rotation(rng);
    const Bingham r = rotated(b, u);
    CHECK(r.kappa() == b.kappa());
    CHECK(r.log_normalizer() == b.log_normalizer());
    for (int k = 0; k < 20; ++k) {
      // Points near the mode as well as anywhere: the density spans hundreds of nats.
      const Quaternion x = k % 2 ? random_rotation(rng)
                                 : Quaternion::from_wxyz((b.mode() + 0.05 * random_unit(rng)).normalized());
      const double expected = b.log_density(x);
      CHECK(std::abs(r.log_density(u * x) - expected) <= 1e-12 * std::max(1.0, std::abs(expected)));
    }
  }
  CHECK(rotated(Bingham::uniform(), bmm::test::axis_angle(0.3, 0, 0, 1)).kappa().isZero(0.0));
}

TEST_CASE("composed_scatter equals a Monte-Carlo estimate of E[(n o u o y)(n o u o y)^T] (5 standard errors)") {
  std::mt19937_64 rng(13);
  const Bingham y(Eigen::Vector3d(-900, -480, -27), random_basis(rng));
  const Quaternion u = random_rotation(rng);
  SUBCASE("isotropic process noise about the identity") {
    const Bingham noise = gaussian_noise(-50);
    check_scatter_by_monte_carlo(noise, y, u, composed_scatter(noise.scatter(), rotated(y, u).scatter()), 100);
  }
  SUBCASE("anisotropic noise with a general basis") {
    const Bingham noise(Eigen::Vector3d(-200, -60, -10), random_basis(rng));
    check_scatter_by_monte_carlo(noise, y, u, composed_scatter(noise.scatter(), rotated(y, u).scatter()), 200);
  }
  SUBCASE("a broad state and sharp noise") {
    const Bingham broad(Eigen::Vector3d(-5, -2, -1), random_basis(rng));
    const Bingham noise = gaussian_noise(-2000);
    check_scatter_by_monte_carlo(noise, broad, u, composed_scatter(noise.scatter(), rotated(broad, u).scatter()), 300);
  }
}

TEST_CASE("isotropic noise: composed_scatter = (1 - 4 b) S + b I, b the noise's moment about each axis") {
  std::mt19937_64 rng(14);
  for (const double kp : {-1e-3, -1.0, -50.0, -2000.0, -1e6}) {
    const Bingham noise = gaussian_noise(kp);
    const double b = noise.moments()[0];
    CHECK(noise.moments()[1] == doctest::Approx(b).epsilon(1e-12));
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::Matrix4d S = Bingham(Eigen::Vector3d(-900, -480, -27), random_basis(rng)).scatter();
      const Eigen::Matrix4d closed = (1 - 4 * b) * S + b * Eigen::Matrix4d::Identity();
      CAPTURE(kp);
      CHECK((composed_scatter(noise.scatter(), S) - closed).cwiseAbs().maxCoeff() <= 1e-15);
    }
  }
}

TEST_CASE("compose: the fit reproduces the composed moment, and the limits of uniform and of very sharp noise") {
  std::mt19937_64 rng(15);
  const Bingham y(Eigen::Vector3d(-900, -480, -27), random_basis(rng));
  const Bingham noise(Eigen::Vector3d(-300, -100, -40), random_basis(rng));
  const Bingham c = compose(noise, y);
  const Eigen::Matrix4d S = composed_scatter(noise.scatter(), y.scatter());
  CHECK((c.scatter() - S).cwiseAbs().maxCoeff() <= 1e-9);
  // The composition spreads: every concentration of the result is weaker than the state's.
  for (int i = 0; i < 3; ++i) CHECK(c.kappa()[i] > y.kappa()[i]);

  CHECK(compose(Bingham::uniform(), y).kappa().isZero(0.0));
  CHECK(compose(noise, Bingham::uniform()).kappa().isZero(0.0));

  // Noise of spread ~1e-5 rad changes the concentrations by ~1e-6 relative.
  const Bingham still = compose(gaussian_noise(-1e9), y);
  for (int i = 0; i < 3; ++i) CHECK(std::abs(still.kappa()[i] - y.kappa()[i]) <= 1e-5 * std::abs(y.kappa()[i]));
  CHECK(std::abs(std::abs(still.mode().dot(y.mode())) - 1) <= 1e-12);
}

TEST_CASE("predict: each component rotated and composed, the log-weights unchanged") {
  std::mt19937_64 rng(16);
  const std::vector<double> log_weights = {-0.5, -1.5, -1e4, -std::numeric_limits<double>::infinity()};
  std::vector<Bingham> components;
  for (int i = 0; i < 3; ++i) components.emplace_back(Eigen::Vector3d(-900, -480, -27 - i), random_basis(rng));
  components.push_back(Bingham::uniform());
  const BinghamMixture m = BinghamMixture::from_log_weights(log_weights, components);
  const Quaternion u = random_rotation(rng);
  const Bingham noise = gaussian_noise(-80);
  const BinghamMixture p = predict(m, u, noise);
  REQUIRE(p.size() == m.size());
  for (std::size_t i = 0; i < m.size(); ++i) {
    CHECK(p.log_weights()[i] == m.log_weights()[i]);
    const Bingham expected = compose(noise, rotated(m.component(i), u));
    CHECK(p.component(i).kappa() == expected.kappa());
    CHECK(p.component(i).basis() == expected.basis());
  }
}

TEST_CASE("rotated(mixture, u, out): every component rotated, the weights carried") {
  std::mt19937_64 rng(17);
  std::vector<Bingham> components;
  for (int i = 0; i < 3; ++i) components.emplace_back(Eigen::Vector3d(-90, -40, -4 - i), random_basis(rng));
  components.push_back(Bingham::uniform());
  BinghamMixture m({0.5, 0.3, 0.15, 0.05}, components);
  const Quaternion u = random_rotation(rng);
  BinghamMixture out;
  rotated(m, u, out);
  REQUIRE(out.size() == m.size());
  for (std::size_t i = 0; i < m.size(); ++i) {
    CHECK(out.weight(i) == doctest::Approx(m.weight(i)).epsilon(1e-15));
    CHECK(out.component(i).basis() == rotated(m.component(i), u).basis());
  }
  check_contains(invalid_argument_of([&] { rotated(m, u, m); }), {"must not be the input"});
}

TEST_CASE("rotated and predict refuse a non-unit or NaN rotation, naming it") {
  const Bingham b(Eigen::Vector3d(-10, -5, -1), Eigen::Matrix4d::Identity());
  const BinghamMixture m(b);
  const Bingham noise = gaussian_noise(-10);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const Quaternion& u : {Quaternion{2, 0, 0, 0}, Quaternion{0, 0, 0, 0}, Quaternion{nan, 0, 0, 0}}) {
    check_contains(invalid_argument_of([&] { (void)rotated(b, u); }), {"rotated: rotation u", "expected a unit quaternion"});
    check_contains(invalid_argument_of([&] { (void)predict(m, u, noise); }), {"predict: rotation u"});
    BinghamMixture out;
    check_contains(invalid_argument_of([&] { rotated(m, u, out); }), {"rotated: rotation u"});
  }
}
