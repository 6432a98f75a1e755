// The BinghamMixture value type: validation, normalization, and the scalar log-density.
#include "bmm/models/mixture.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <random>

using namespace bmm;

TEST_CASE("mixture density is the weighted sum and integrates to one") {
  std::mt19937_64 rng(31);
  const BinghamMixture m({0.2, 0.5, 0.3}, {Bingham({-30, -10, -2}, test::random_basis(rng)),
                                           Bingham({-5, -5, 0}, test::random_basis(rng)), Bingham::uniform()});
  for (int t = 0; t < 50; ++t) {
    const Eigen::Vector4d x = test::random_unit(rng);
    double direct = 0;
    for (std::size_t i = 0; i < m.size(); ++i) direct += m.weight(i) * m.component(i).density(x);
    CHECK(m.log_density(x) == doctest::Approx(std::log(direct)).epsilon(1e-13));
  }
  const double mass = test::integrate_sphere([&](const Eigen::Vector4d& x) { return std::exp(m.log_density(x)); });
  CHECK(std::abs(mass - 1) < 1e-11);
}

TEST_CASE("log-weights far below the double range keep their ratios") {
  const Bingham a({-10, -10, -10}, Eigen::Matrix4d::Identity());
  const double lw[] = {-2000.0, -2000.0 + std::log(3.0), -INFINITY};
  const BinghamMixture m = BinghamMixture::from_log_weights(lw, {a, a, a});
  CHECK(m.weight(0) == doctest::Approx(0.25).epsilon(1e-14));
  CHECK(m.weight(1) == doctest::Approx(0.75).epsilon(1e-14));
  CHECK(m.weight(2) == 0.0);
  CHECK(std::isfinite(m.log_density(Eigen::Vector4d(0, 0, 0, 1))));
}

TEST_CASE("invalid weights are rejected with a message naming them") {
  const Bingham b;
  CHECK_THROWS_WITH_AS(BinghamMixture({0.5, 0.6}, {b, b}), doctest::Contains("weights sum to 1.1"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(BinghamMixture({1.5, -0.5}, {b, b}), doctest::Contains("weight 1 = -0.5"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(BinghamMixture({1.0}, {b, b}), doctest::Contains("1 weights for 2 components"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(BinghamMixture({}, {}), doctest::Contains("no components"), std::invalid_argument);
  CHECK_THROWS_AS(BinghamMixture({NAN, 1.0}, {b, b}), std::invalid_argument);
  CHECK_THROWS_WITH_AS(BinghamMixture::from_unnormalized({0.0, 0.0}, {b, b}), doctest::Contains("sum to zero"), std::invalid_argument);
  const double lw[] = {-INFINITY, -INFINITY};
  CHECK_THROWS_WITH_AS(BinghamMixture::from_log_weights(lw, {b, b}), doctest::Contains("-inf"), std::invalid_argument);
  // Within the tolerance the weights are renormalized exactly.
  const BinghamMixture m({0.5 + 4e-10, 0.5}, {b, b});
  CHECK(m.weight(0) + m.weight(1) == doctest::Approx(1.0).epsilon(1e-16));
}

TEST_CASE("in-place assignment equals the factories, reuses storage and leaves *this unchanged on error") {
  const Bingham a({-10, -5, -1}, Eigen::Matrix4d::Identity());
  const Bingham b;  // uniform
  const std::vector<double> w = {2.0, 6.0};
  const std::vector<Bingham> comps = {a, b};
  BinghamMixture m;
  m.reserve(4);
  m.assign_unnormalized(w, comps);
  const BinghamMixture f = BinghamMixture::from_unnormalized(w, comps);
  REQUIRE(m.size() == 2);
  CHECK(m.weight(0) == f.weight(0));
  CHECK(m.weight(1) == f.weight(1));
  CHECK(m.weight(0) == doctest::Approx(0.25).epsilon(1e-15));
  CHECK(m.log_weights()[1] == f.log_weights()[1]);
  const Eigen::Vector4d x = Eigen::Vector4d(0.3, -0.2, 0.5, 0.7).normalized();
  CHECK(m.log_density(x) == f.log_density(x));

  // Log-weights: the same as from_log_weights, also for a weight that underflows.
  const double lw[] = {-1000.0, 0.0};
  m.assign_log_weights(lw, comps);
  const BinghamMixture g = BinghamMixture::from_log_weights(lw, comps);
  CHECK(m.weight(0) == 0.0);
  CHECK(m.log_weights()[0] == g.log_weights()[0]);
  CHECK(m.log_weights()[0] == doctest::Approx(-1000.0).epsilon(1e-15));
  // The batch kernel's cached coefficients follow the assignment.
  std::vector<double> wq{x[0]}, xq{x[1]}, yq{x[2]}, zq{x[3]}, out(1);
  m.log_density(QuaternionSpan<double>{wq, xq, yq, zq}, std::span<double>(out));
  CHECK(out[0] == doctest::Approx(g.log_density(x)).epsilon(1e-12));

  // Errors: named, and the mixture keeps its previous value.
  const std::vector<double> bad = {1.0, -1.0};
  CHECK_THROWS_WITH_AS(m.assign_unnormalized(bad, comps), doctest::Contains("weight 1 = -1"), std::invalid_argument);
  const double nan_lw[] = {NAN, 0.0};
  CHECK_THROWS_WITH_AS(m.assign_log_weights(nan_lw, comps), doctest::Contains("log-weight 0"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(m.assign_unnormalized(std::vector<double>{1.0}, comps), doctest::Contains("1 weights for 2"),
                       std::invalid_argument);
  CHECK(m.log_weights()[0] == g.log_weights()[0]);
  CHECK(m.weight(1) == 1.0);
}
