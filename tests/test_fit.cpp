// Maximum-likelihood fit: reference fits, exact round trips through the normalizer's moments, recovery
// from samples within the estimator's sampling error, degenerate scatter and bad input.
#include "bmm/models/fit.hpp"

#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/sampling.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <random>

using namespace bmm;
using bmm::test::relative_error;

TEST_CASE("reference fits: scatter eigenvalues -> concentrations") {
  double worst = 0;
  for (const auto& f : test::reference()["fits"]) {
    const auto& m = f["scatter_eigenvalues"];
    const Eigen::Vector3d k = fit_concentrations({m[0].get<double>(), m[1].get<double>(), m[2].get<double>()});
    for (int i = 0; i < 3; ++i) {
      const double z = f["z"][i].get<double>();
      const double err = std::abs(k[i] - z) / std::max(1.0, std::abs(z));
      worst = std::max(worst, err);
    }
  }
  MESSAGE("reference fits: max relative error " << worst);
  CHECK(worst < 1e-8);
}

TEST_CASE("fit(moments(K)) = K from 0 down to -1e5, repeated values and zeros included") {
  const Eigen::Vector3d cases[] = {{0, 0, 0},        {-1e-3, 0, 0},      {-1, -1, -1},     {-10, -2, -1},
                                   {-900, -480, -27}, {-1e5, -1e5, -1e5}, {-1e5, -3, 0},    {-5e4, -5e4, 0},
                                   {-120, -120, 0},   {-2e4, -1e3, -10},  {-0.3, -0.2, -0.1}};
  for (const auto& k : cases) {
    const Eigen::Vector3d m = log_normalizer_derivatives(k).dlog_F.head<3>();
    const Eigen::Vector3d fitted = fit_concentrations(m);
    for (int i = 0; i < 3; ++i) CHECK(std::abs(fitted[i] - k[i]) <= 1e-7 * std::max(1.0, std::abs(k[i])));
  }
}

TEST_CASE("fit of a scatter matrix recovers K and V (W diag(K) W^T compared, signs free)") {
  std::mt19937_64 rng(21);
  for (const Eigen::Vector3d& k : {Eigen::Vector3d(-60, -20, -3), Eigen::Vector3d(-500, -500, -1)}) {
    const Bingham b(k, test::random_basis(rng));
    const Bingham f = fit_bingham(b.scatter());
    CHECK((f.parameter_matrix() - b.parameter_matrix()).cwiseAbs().maxCoeff() < 1e-6 * std::abs(k[0]));
  }
}

TEST_CASE("fit(sample(B)) recovers B within the sampling error") {
  // The ML estimate of the natural parameters K is asymptotically normal with covariance H^-1 / n,
  // H the Hessian of log F (the Fisher information of an exponential family); eigenvector estimation
  // adds only second-order terms to the eigenvalues. Critical value: 5 standard errors per entry.
  std::mt19937_64 rng(8);
  const Bingham b({-200, -40, -5}, test::random_basis(rng));
  const std::size_t n = 200000;
  const QuaternionArray<double> s = sample(b, n, 1234);
  const Bingham f = fit_bingham(s.view());
  const Eigen::Matrix3d H = log_normalizer_derivatives(b.kappa(), true).hess_log_F.topLeftCorner<3, 3>();
  const Eigen::Matrix3d cov = H.inverse() / double(n);
  for (int i = 0; i < 3; ++i) CHECK(std::abs(f.kappa()[i] - b.kappa()[i]) < 5 * std::sqrt(cov(i, i)));
  CHECK(std::abs(std::abs(f.mode().dot(b.mode())) - 1) < 1e-4);
}

TEST_CASE("weights: a weighted fit equals the fit of the repeated samples") {
  std::mt19937_64 rng(4);
  QuaternionArray<double> few, repeated;
  std::vector<double> w;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector4d q = test::random_unit(rng);
    const int copies = 1 + i % 3;
    few.push_back(Quaternion::from_wxyz(q));
    w.push_back(copies);
    for (int c = 0; c < copies; ++c) repeated.push_back(Quaternion::from_wxyz(i % 2 ? Eigen::Vector4d(-q) : q));
  }
  const Bingham a = fit_bingham(few.view(), w), b = fit_bingham(repeated.view());
  CHECK((a.parameter_matrix() - b.parameter_matrix()).cwiseAbs().maxCoeff() < 1e-8);
}

TEST_CASE("degenerate sample sets give finite, meaningful fits") {
  const Quaternion q = Quaternion(0.5, 0.5, -0.5, 0.5);
  QuaternionArray<double> same;
  for (int i = 0; i < 10; ++i) same.push_back(i % 2 ? -q : q);  // antipodal copies: one rotation
  const Bingham f = fit_bingham(same.view());
  const FitOptions defaults;
  for (int i = 0; i < 3; ++i) CHECK(f.kappa()[i] == defaults.min_kappa);
  CHECK(std::abs(std::abs(f.mode().dot(q.wxyz())) - 1) < 1e-12);

  // Four orthogonal quaternions: isotropic scatter, the uniform distribution.
  QuaternionArray<double> four;
  for (int i = 0; i < 4; ++i) four.push_back(Quaternion::from_wxyz(Eigen::Matrix4d::Identity().col(i)));
  const Bingham u = fit_bingham(four.view());
  CHECK(u.kappa().cwiseAbs().maxCoeff() < 1e-9);

  // Two points: a great circle (k3 = 0, k1 = k2 at the clamp).
  QuaternionArray<double> two;
  two.push_back(Quaternion(1, 0, 0, 0));
  two.push_back(Quaternion(0, 1, 0, 0));
  const Bingham g = fit_bingham(two.view());
  CHECK(std::abs(g.kappa()[2]) < 1e-9);
  CHECK(g.kappa()[0] == defaults.min_kappa);
  CHECK(std::isfinite(g.log_normalizer()));
}

TEST_CASE("bad input is rejected with a message naming the problem") {
  QuaternionArray<double> s;
  s.push_back(Quaternion(1, 0, 0, 0));
  s.push_back(Quaternion(0.9, 0, 0, 0));
  CHECK_THROWS_WITH_AS(fit_bingham(s.view()), doctest::Contains("sample 1 is not a unit quaternion"), std::invalid_argument);
  s.set(1, Quaternion(0, 1, 0, 0));
  const std::vector<double> negative{1, -1}, zero{0, 0}, short_w{1};
  CHECK_THROWS_WITH_AS(fit_bingham(s.view(), negative), doctest::Contains("weight 1"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(fit_bingham(s.view(), zero), doctest::Contains("sum to zero"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(fit_bingham(s.view(), short_w), doctest::Contains("1 weights for 2 samples"), std::invalid_argument);
  s.set(0, Quaternion(NAN, 0, 0, 0));
  CHECK_THROWS_AS(fit_bingham(s.view()), std::invalid_argument);
  CHECK_THROWS_WITH_AS(fit_concentrations({0.45, 0.1, 0.1}), doctest::Contains("must be the largest"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(fit_concentrations({-0.1, 0.1, 0.1}), doctest::Contains("m1"), std::invalid_argument);
  FitOptions o;
  o.min_kappa = 1;
  CHECK_FALSE(o.IsValid());
  CHECK_THROWS_AS(fit_concentrations({0.1, 0.1, 0.1}, o), std::invalid_argument);
  CHECK_THROWS_WITH_AS(fit_bingham(Eigen::Matrix4d::Identity()), doctest::Contains("trace 4"), std::invalid_argument);
}

TEST_CASE("fit_concentrations_with_log_normalizer: the same K, and log F at K as the normalizer computes it") {
  const Eigen::Vector3d cases[] = {{0, 0, 0}, {-1, -1, -1}, {-10, -2, -1}, {-900, -480, -27}, {-1e5, -3, 0}, {-1e12, -1e6, -0.5}};
  const FitOptions o{.min_kappa = kMinConcentration};
  for (const auto& k : cases) {
    const Eigen::Vector3d m = log_normalizer_derivatives(k).dlog_F.head<3>();
    const ConcentrationFit f = fit_concentrations_with_log_normalizer(m, o);
    const Eigen::Vector3d plain = fit_concentrations(m, o);
    for (int i = 0; i < 3; ++i) CHECK(f.kappa[i] == plain[i]);  // one solve, two ways of calling it
    // log F at the returned K, against an independent evaluation (log_normalizer alone); they may
    // differ by rounding only (1e-14 of |log F| + 1 covers the 2.3e-14 relative accuracy of F).
    const double direct = log_normalizer(f.kappa);
    CHECK(std::abs(f.log_F - direct) <= 1e-13 * (1 + std::abs(direct)));
  }
  CHECK_THROWS_AS(fit_concentrations_with_log_normalizer(Eigen::Vector3d(0.5, 0.3, 0.3)), std::invalid_argument);
}
