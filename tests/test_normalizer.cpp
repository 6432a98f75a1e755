// The normalization constant F(K) and its derivatives against independent computations:
// 30-digit reference values (tests/data), closed forms, a direct integral over S^3 and finite
// differences.
#include "bmm/kernels/normalizer.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

using namespace bmm;
using bmm::test::relative_error;

namespace {
constexpr double kTwoPi2 = 2 * std::numbers::pi * std::numbers::pi;

Eigen::Vector3d head3(const nlohmann::json& z) { return {z[0].get<double>(), z[1].get<double>(), z[2].get<double>()}; }

// F(-a, 0, 0) = 2 pi^2 e^{-x} (I0(x) + I1(x)), x = a/2 (integrate the Bessel form of F in closed form);
// for large x by the asymptotic series of e^{-x} I_nu(x) in long double (terms decrease up to k ~ 2x).
long double F_a00(long double a) {
  const long double x = a / 2;
  if (x < 30) return kTwoPi2 * std::exp(-x) * (std::cyl_bessel_i(0.0L, x) + std::cyl_bessel_i(1.0L, x));
  long double t0 = 1, t1 = 1, s = 0;
  for (int k = 1; k < 40; ++k) {
    s += t0 + t1;
    t0 *= (2.0L * k - 1) * (2.0L * k - 1) / (8.0L * k * x);
    t1 *= ((2.0L * k - 1) * (2.0L * k - 1) - 4) / (8.0L * k * x);
  }
  return kTwoPi2 * s / std::sqrt(2 * std::numbers::pi_v<long double> * x);
}

// F(-k, -k, -k) = 2 pi^2 1F1(3/2; 2; -k) ~ 2 pi^2 / sqrt(pi) k^{-3/2} sum_n (3/2)_n (1/2)_n / n! k^{-n}
// (asymptotic; exponentially small remainder e^{-k}, so exact to long double for k >= 500).
long double F_kkk(long double k) {
  long double t = 1, s = 0;
  for (int n = 0; n < 40 && std::abs(t) > 1e-30L; ++n) {
    s += t;
    t *= (1.5L + n) * (0.5L + n) / ((n + 1) * k);
  }
  return kTwoPi2 / std::sqrt(std::numbers::pi_v<long double>) * std::pow(k, -1.5L) * s;
}
}  // namespace

TEST_CASE("F, dlogF and the Hessian match the 30-digit reference grid (0 .. -5000)") {
  double worst_F = 0, worst_d = 0, worst_h = 0;
  for (const auto& g : test::reference()["grid"]) {
    const Eigen::Vector3d k = head3(g["z"]);
    const NormalizerDerivatives d = log_normalizer_derivatives(k, true);
    const double F = std::exp(d.log_F);
    worst_F = std::max(worst_F, relative_error(F, g["F"].get<double>()));
    CHECK(std::abs(log_normalizer(k) - d.log_F) <= 1e-14 * std::max(1.0, std::abs(d.log_F)));
    for (int i = 0; i < 4; ++i) worst_d = std::max(worst_d, relative_error(d.dlog_F[i], g["dlogF"][i].get<double>()));
    // Hessian entries relative to the largest diagonal entry (off-diagonals can be ~0 by symmetry).
    double scale = 0;
    for (int i = 0; i < 4; ++i) scale = std::max(scale, std::abs(g["hess_logF"][i][i].get<double>()));
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        worst_h = std::max(worst_h, std::abs(d.hess_log_F(i, j) - g["hess_logF"][i][j].get<double>()) / scale);
  }
  MESSAGE("grid: max rel err F " << worst_F << ", dlogF " << worst_d << ", Hessian " << worst_h);
  CHECK(worst_F <= 1e-12);
  CHECK(worst_d <= 1e-10);
  CHECK(worst_h <= 2e-10);  // the contract in normalizer.hpp
}

TEST_CASE("special values and F(0) = 2 pi^2") {
  CHECK(relative_error(std::exp(log_normalizer({0, 0, 0})), kTwoPi2) <= 1e-13);
  for (const auto& [key, v] : test::reference()["special_values"].items()) {
    if (key == "closed_forms") continue;
    double z[3];
    CHECK(std::sscanf(key.c_str(), "(%lf, %lf, %lf", &z[0], &z[1], &z[2]) == 3);
    CHECK(relative_error(std::exp(log_normalizer({z[0], z[1], z[2]})), v["F"].get<double>()) <= 1e-12);
  }
}

TEST_CASE("closed forms down to k = -1e12: F(-a,-a,0), F(-a,0,0), F(-k,-k,-k) and their derivatives") {
  for (double a : {1e-3, 0.5, 3.0, 40.0, 900.0, 5e3, 1e4, 1e5, 1e6, 1e8, 1e10, 1e12}) {
    // F(-a,-a,0) = 2 pi^2 (1 - e^-a)/a; each of the two equal moments is half of
    // -d/da log F = 1/a - e^-a / (1 - e^-a).
    const NormalizerDerivatives d = log_normalizer_derivatives({-a, -a, 0});
    const double expected = kTwoPi2 * -std::expm1(-a) / a;
    CHECK(relative_error(std::exp(d.log_F), expected) <= 1e-12);
    const double m = 0.5 * (1 / a - std::exp(-a) / -std::expm1(-a));
    CHECK(relative_error(d.dlog_F[0], m) <= 1e-10);
    CHECK(relative_error(d.dlog_F[1], m) <= 1e-10);
    // k3 = k4 = 0: the third moment (computed on the contour) and the fourth (1 - the others) agree.
    CHECK(relative_error(d.dlog_F[2], 0.5 - m) <= 1e-10);
    CHECK(relative_error(d.dlog_F[3], 0.5 - m) <= 1e-10);

    CHECK(relative_error(std::exp(log_normalizer({-a, 0, 0})), double(F_a00(a))) <= 1e-12);
    // 1F1 is evaluated here only where its asymptotic series is exact to long double.
    if (a >= 900) CHECK(relative_error(std::exp(log_normalizer({-a, -a, -a})), double(F_kkk(a))) <= 1e-12);
  }
}

TEST_CASE("F against a direct numerical integral over S^3") {
  const Eigen::Vector3d cases[] = {{-10, -2, -1}, {-3, -1, 0}, {-0.1, 0, 0}, {-20, -20, -5}, {-7, -7, -7}};
  for (const auto& k : cases) {
    const double direct = test::integrate_sphere([&](const Eigen::Vector4d& x) {
      return std::exp(k[0] * x[0] * x[0] + k[1] * x[1] * x[1] + k[2] * x[2] * x[2]);
    });
    CHECK(relative_error(std::exp(log_normalizer(k)), direct) <= 1e-12);
    // The moments are E[x_i^2] under the normalized density.
    const NormalizerDerivatives d = log_normalizer_derivatives(k);
    for (int i = 0; i < 4; ++i) {
      const double mi = test::integrate_sphere([&](const Eigen::Vector4d& x) {
        return x[i] * x[i] * std::exp(k[0] * x[0] * x[0] + k[1] * x[1] * x[1] + k[2] * x[2] * x[2]);
      }) / direct;
      CHECK(relative_error(d.dlog_F[i], mi) <= 1e-10);
    }
    // Hessian entries are covariances of the squared coordinates, including the z4 row and column.
    const NormalizerDerivatives h = log_normalizer_derivatives(k, true);
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) {
        const double e = test::integrate_sphere([&](const Eigen::Vector4d& x) {
          return x[i] * x[i] * x[j] * x[j] * std::exp(k[0] * x[0] * x[0] + k[1] * x[1] * x[1] + k[2] * x[2] * x[2]);
        }) / direct;
        CHECK(std::abs(h.hess_log_F(i, j) - (e - h.dlog_F[i] * h.dlog_F[j])) <= 2e-10 * std::max(std::abs(h.hess_log_F(i, i)), std::abs(h.hess_log_F(j, j))));
      }
  }
}

TEST_CASE("derivatives against central finite differences, -0.2 .. -1e5") {
  // Every case keeps k +- h inside k <= 0. Truncation error is O(h^2) relative with h = 1e-4 |k|.
  const Eigen::Vector3d cases[] = {{-1, -0.5, -0.2}, {-30, -10, -1}, {-900, -480, -27}, {-5e4, -300, -2}, {-1e5, -1e5, -9e4}};
  for (const auto& k : cases) {
    const NormalizerDerivatives d = log_normalizer_derivatives(k, true);
    for (int i = 0; i < 3; ++i) {
      const double h = 1e-4 * std::abs(k[i]);
      Eigen::Vector3d kp = k, km = k;
      kp[i] += h;
      km[i] -= h;
      const double fd = (log_normalizer(kp) - log_normalizer(km)) / (2 * h);
      CHECK(std::abs(fd - d.dlog_F[i]) <= 1e-6 * std::abs(d.dlog_F[i]));
      // Hessian column by differencing the analytic gradient.
      const NormalizerDerivatives dp = log_normalizer_derivatives(kp), dm = log_normalizer_derivatives(km);
      for (int j = 0; j < 3; ++j) {
        const double fd2 = (dp.dlog_F[j] - dm.dlog_F[j]) / (2 * h);
        const double scale = std::sqrt(std::abs(d.hess_log_F(i, i) * d.hess_log_F(j, j)));
        CHECK(std::abs(fd2 - d.hess_log_F(i, j)) <= 1e-5 * scale);
      }
    }
  }
}

TEST_CASE("order of the concentrations does not matter, moments are permuted with them") {
  const NormalizerDerivatives a = log_normalizer_derivatives({-50, -3, -700}, true);
  const NormalizerDerivatives b = log_normalizer_derivatives({-700, -50, -3}, true);
  CHECK(relative_error(a.log_F, b.log_F) <= 1e-14);
  CHECK(relative_error(a.dlog_F[0], b.dlog_F[1]) <= 1e-13);
  CHECK(relative_error(a.dlog_F[1], b.dlog_F[2]) <= 1e-13);
  CHECK(relative_error(a.dlog_F[2], b.dlog_F[0]) <= 1e-13);
  CHECK(relative_error(a.hess_log_F(0, 2), b.hess_log_F(1, 0)) <= 1e-9);
}

TEST_CASE("invalid concentrations are rejected with a message naming them") {
  const double nan = std::nan("");
  CHECK_THROWS_WITH_AS(log_normalizer({-1, 2, -3}), doctest::Contains("k2 = 2"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(log_normalizer({nan, -1, -3}), doctest::Contains("k1"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(log_normalizer_derivatives({-1, -1, INFINITY}), doctest::Contains("k3"), std::invalid_argument);
  CHECK_THROWS_AS(log_normalizer({-1, -1, -INFINITY}), std::invalid_argument);
  CHECK_THROWS_WITH_AS(log_normalizer({-1e13, -1, -1}), doctest::Contains("and >= -1e+12"), std::invalid_argument);
  CHECK(std::isfinite(log_normalizer({kMinConcentration, kMinConcentration, kMinConcentration})));
}
