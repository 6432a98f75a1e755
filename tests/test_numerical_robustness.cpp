// Numerical robustness: concentrations from 0 down to -1e5 and repeated ones, great circles
// (k = 0) and uniform components in products, fits and reductions, degenerate sample sets (all
// identical, two antipodal clusters, 4 points) and mixtures whose weights underflow. Results must stay
// finite and meaningful: each case checks a property that holds exactly (normalization, sign
// symmetry, an identity) or a recovery with a stated tolerance.
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/engine/reduction.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/fit.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_product.hpp"
#include "bmm/models/sampling.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

using namespace bmm;

namespace {

bool finite(const Bingham& b) {
  return b.kappa().allFinite() && b.basis().allFinite() && std::isfinite(b.log_normalizer()) && b.moments().allFinite() &&
         std::isfinite(b.entropy());
}

bool finite(const BinghamMixture& m) {
  double sum = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (!(std::isfinite(m.weight(i)) && finite(m.component(i)))) return false;
    sum += m.weight(i);
  }
  return !m.empty() && std::abs(sum - 1) < 1e-12;
}

QuaternionArray<double> copies(const Quaternion& q, std::size_t n) {
  QuaternionArray<double> a(n);
  for (std::size_t i = 0; i < n; ++i) a.set(i, q);
  return a;
}

}  // namespace

TEST_CASE("concentrations from 0 to -1e5, repeated or not: normalizer, moments, entropy, sampling, fit") {
  std::mt19937_64 rng(9001);
  const std::vector<Eigen::Vector3d> ks = {
      {0, 0, 0},         {-1e-8, 0, 0},         {-1, -1, -1},      {-100, -100, 0},  {-1e4, -1e4, -1e4},
      {-1e5, -1e5, -1e5}, {-1e5, -1e5, 0},      {-1e5, -1, 0},     {-1e5, -1e4, -1}, {-27, -27, -27},
  };
  for (const Eigen::Vector3d& k : ks) {
    CAPTURE(k.transpose());
    const Bingham b(k, test::random_basis(rng));
    REQUIRE(finite(b));
    // Moments E[(v_i . x)^2] are a distribution over the four axes.
    CHECK(b.moments().sum() == doctest::Approx(1.0).epsilon(1e-12));
    CHECK((b.moments().array() >= 0).all());
    // Entropy <= log(2 pi^2), the uniform's, with equality only at K = 0.
    CHECK(b.entropy() <= std::log(2 * std::numbers::pi * std::numbers::pi) + 1e-12);
    const QuaternionArray<double> s = sample(b, 20000, 3);
    bool unit = true;
    for (std::size_t i = 0; i < s.size(); ++i) unit = unit && std::abs(s[i].norm() - 1) < 1e-12;
    CHECK(unit);
    // The fit of 20k samples recovers each concentration within 5% (sampling error of kappa_i is
    // ~ sqrt(2 / n) |kappa_i| ~ 1%) or, for |k| < 2, within 0.1 absolute (limited by the samples).
    const Bingham f = fit_bingham(s.view());
    REQUIRE(finite(f));
    for (int i = 0; i < 3; ++i) {
      CAPTURE(i);
      CHECK(std::abs(f.kappa()[i] - b.kappa()[i]) <= std::max(0.05 * std::abs(b.kappa()[i]), 0.1));
    }
  }
}

TEST_CASE("degenerate sample sets: all identical, two antipodal clusters, four points") {
  const Quaternion q = Quaternion(0.3, -0.5, 0.1, 0.8).normalized();
  // All identical: the scatter is rank one; every concentration clamps at min_kappa, the mode is q.
  const Bingham same = fit_bingham(copies(q, 1000).view());
  REQUIRE(finite(same));
  CHECK(same.kappa()[0] == doctest::Approx(FitOptions{}.min_kappa));
  CHECK(angular_distance_deg(same.mode_quaternion(), q) < 1e-9);
  // q and -q are one rotation: antipodal clusters fit exactly as one cluster (scatter is sign-free).
  const Bingham b({-300, -200, -100}, Eigen::Matrix4d::Identity());
  QuaternionArray<double> s = sample(b, 4000, 5), mixed = s;
  for (std::size_t i = 0; i < mixed.size(); i += 2) mixed.set(i, -s[i]);
  const Bingham f1 = fit_bingham(s.view()), f2 = fit_bingham(mixed.view());
  REQUIRE(finite(f2));
  for (int i = 0; i < 3; ++i) CHECK(f2.kappa()[i] == doctest::Approx(f1.kappa()[i]).epsilon(1e-9));
  CHECK(angular_distance_deg(f1.mode_quaternion(), f2.mode_quaternion()) < 1e-7);
  // Four points: a finite Bingham whose mode is the points' principal axis.
  QuaternionArray<double> four(4);
  four.set(0, q);
  four.set(1, (q * Quaternion(0.999, 0.01, 0, 0)).normalized());
  four.set(2, (q * Quaternion(0.999, 0, 0.01, 0)).normalized());
  four.set(3, -(q * Quaternion(0.999, 0, 0, 0.01)).normalized());
  const Bingham f4 = fit_bingham(four.view());
  REQUIRE(finite(f4));
  CHECK(angular_distance_deg(f4.mode_quaternion(), q) < 1.0);
  // The mixture fitters on the same degenerate sets: finite mixtures, the mode kept.
  for (const MixtureFitMethod method : {MixtureFitMethod::sample_consensus, MixtureFitMethod::em}) {
    CAPTURE(static_cast<int>(method));
    MixtureFitOptions o;
    o.method = method;
    const auto fitter = make_mixture_fitter(o);
    const BinghamMixture m = fitter->fit(copies(q, 2000).view(), 1);
    REQUIRE(finite(m));
    MapEstimator map;
    CHECK(angular_distance_deg(map.estimate(m, 2).mode, q) < 0.1);
    const BinghamMixture a = fitter->fit(mixed.view(), 1);
    CHECK(finite(a));
  }
}

TEST_CASE("great circles and uniform components in products and reductions") {
  std::mt19937_64 rng(9002);
  const Bingham circle_a({-200, -200, 0}, test::random_basis(rng));
  const Bingham circle_b({-200, -200, 0}, test::random_basis(rng));
  const Bingham uniform;
  // Two great circles on S^3 (two-dimensional bands) meet: their product is a proper, finite Bingham.
  const BinghamProduct p = multiply(circle_a, circle_b);
  REQUIRE(finite(p.product));
  CHECK(std::isfinite(p.log_integral));
  // Uniform times X is X, with log-integral -log(2 pi^2) (the uniform density).
  const BinghamProduct u = multiply(uniform, circle_a);
  CHECK(u.product.kappa().isApprox(circle_a.kappa(), 1e-12));
  CHECK(u.log_integral == doctest::Approx(-std::log(2 * std::numbers::pi * std::numbers::pi)).epsilon(1e-12));
  // Mixtures of great circles and uniforms: product and reduction stay finite and normalized.
  std::vector<Bingham> comps;
  std::vector<double> w;
  for (int i = 0; i < 12; ++i) {
    comps.push_back(i % 4 == 3 ? uniform : Bingham({-100.0 * (1 + i), -50, 0}, test::random_basis(rng)));
    w.push_back(1.0 + i);
  }
  const BinghamMixture a = BinghamMixture::from_unnormalized(w, comps);
  const BinghamMixture prod = multiply(a, a);
  REQUIRE(finite(prod));
  for (const ReductionMethod method : {ReductionMethod::runnalls, ReductionMethod::pruning}) {
    ReductionOptions ro;
    ro.method = method;
    const auto reducer = make_reducer(ro);
    const BinghamMixture r = reducer->reduce(prod, 5);
    CHECK(finite(r));
    CHECK(r.size() <= 5);
  }
}

TEST_CASE("mixtures whose weights underflow keep their ratios through products, reductions and MAP") {
  const Bingham a({-500, -500, -500}, Eigen::Matrix4d::Identity());
  Eigen::Matrix4d V = Eigen::Matrix4d::Identity();
  V.col(3) = Eigen::Vector4d(0, 1, 0, 0);  // mode (0, 1, 0, 0), orthogonal to a's
  V.col(0) = Eigen::Vector4d(0, 0, 0, 1);
  V.col(1) = Eigen::Vector4d(0, 0, 1, 0);
  V.col(2) = Eigen::Vector4d(1, 0, 0, 0);
  const Bingham b({-500, -500, -500}, V);
  // log-weights 0 and -1e4: the second weight is e^-10000, far below the double range.
  const double lw[] = {-1e4, 0.0};
  const BinghamMixture m = BinghamMixture::from_log_weights(lw, {a, b});
  REQUIRE(finite(m));
  CHECK(m.weight(0) == 0.0);
  CHECK(m.log_weights()[0] == doctest::Approx(-1e4).epsilon(1e-12));
  // At a's mode: the log-sum-exp of the two weighted component log-densities, done here by hand.
  const Eigen::Vector4d x = a.basis().col(3);
  const double ta = -1e4 + a.log_density(x), tb = b.log_density(x);
  const double top = std::max(ta, tb);
  const double expected = top + std::log(std::exp(ta - top) + std::exp(tb - top));
  CHECK(m.log_density(x) == doctest::Approx(expected).epsilon(1e-12));
  // The product with itself keeps the ratio in log space (weights e^-20000 and 1, and two cross terms
  // with integrals ~e^-500).
  const BinghamMixture p = multiply(m, m);
  REQUIRE(finite(p));
  CHECK(std::isfinite(p.log_density(Eigen::Vector4d(0, 1, 0, 0))));
  // Reduction and MAP: the heavy component wins.
  RunnallsReducer r;
  const BinghamMixture reduced = r.reduce(p, 1);
  REQUIRE(finite(reduced));
  MapEstimator map;
  CHECK(angular_distance_deg(map.estimate(reduced, 3).mode, Quaternion(0, 1, 0, 0)) < 1.0);
}
