// The Bingham value type: validation, density, moments, entropy, KL and product, each against an
// independent computation (direct integrals over S^3, Monte Carlo, the reference values).
#include "bmm/models/bingham.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <random>

using namespace bmm;
using bmm::test::relative_error;

namespace {
Eigen::Vector3d head3(const nlohmann::json& z) { return {z[0].get<double>(), z[1].get<double>(), z[2].get<double>()}; }
Bingham reference_bingham(const nlohmann::json& z, const nlohmann::json& V) {
  return Bingham(head3(z), test::reference_orientation(V.get<std::string>()));
}
}  // namespace

TEST_CASE("construction validates and sorts") {
  const Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  CHECK_THROWS_WITH_AS(Bingham({-1, 0.5, -2}, I), doctest::Contains("k2 = 0.5 is positive"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(Bingham({std::nan(""), -1, -2}, I), doctest::Contains("k1"), std::invalid_argument);
  Eigen::Matrix4d bad = I;
  bad(0, 1) = 0.1;
  CHECK_THROWS_WITH_AS(Bingham({-1, -1, -2}, bad), doctest::Contains("not orthonormal"), std::invalid_argument);
  bad = I;
  bad(2, 2) = NAN;
  CHECK_THROWS_WITH_AS(Bingham({-1, -1, -2}, bad), doctest::Contains("NaN"), std::invalid_argument);

  // Unsorted K is sorted with its columns; the mode column stays.
  std::mt19937_64 rng(7);
  const Eigen::Matrix4d V = test::random_basis(rng);
  const Bingham b({-5, -50, -1}, V);
  CHECK(b.kappa() == Eigen::Vector3d(-50, -5, -1));
  CHECK((b.basis().col(0) - V.col(1)).norm() < 1e-12);
  CHECK((b.basis().col(1) - V.col(0)).norm() < 1e-12);
  CHECK((b.basis().col(3) - V.col(3)).norm() < 1e-12);
  CHECK((b.parameter_matrix() - Bingham({-50, -5, -1}, b.basis()).parameter_matrix()).norm() < 1e-12);

  // Nearly orthonormal input (within the tolerance) is polished to orthonormal.
  Eigen::Matrix4d near = V;
  near(0, 0) += 5e-7;
  const Bingham c({-1, -2, -3}, near);
  CHECK((c.basis().transpose() * c.basis() - I).cwiseAbs().maxCoeff() < 1e-14);

  const Bingham u;
  CHECK(u.kappa() == Eigen::Vector3d::Zero());
  CHECK(relative_error(u.log_normalizer(), std::log(2 * std::numbers::pi * std::numbers::pi)) < 1e-14);
}

TEST_CASE("density integrates to one, scatter and mode match direct integrals") {
  std::mt19937_64 rng(11);
  const Eigen::Vector3d cases[] = {{-12, -4, -1}, {-6, -6, 0}, {-2, -1, -0.5}};
  for (const auto& k : cases) {
    const Bingham b(k, test::random_basis(rng));
    const double mass = test::integrate_sphere([&](const Eigen::Vector4d& x) { return b.density(x); });
    CHECK(std::abs(mass - 1) < 1e-12);
    const Eigen::Matrix4d S = b.scatter();
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) {
        const double sij = test::integrate_sphere([&](const Eigen::Vector4d& x) { return x[i] * x[j] * b.density(x); });
        CHECK(std::abs(sij - S(i, j)) < 1e-11);
      }
    // The mode maximizes the density: log B(mode) = -log F.
    CHECK(std::abs(b.log_density(b.mode()) + b.log_normalizer()) < 1e-13);
    for (int t = 0; t < 100; ++t) CHECK(b.log_density(test::random_unit(rng)) <= b.log_density(b.mode()) + 1e-12);
    // Antipodal symmetry.
    const Eigen::Vector4d x = test::random_unit(rng);
    CHECK(b.log_density(x) == doctest::Approx(b.log_density(Eigen::Vector4d(-x))).epsilon(1e-14));
  }
}

TEST_CASE("entropy: reference values and a direct integral") {
  for (const auto& e : test::reference()["entropy"]) {
    const Bingham b(head3(e["z"]), Eigen::Matrix4d::Identity());
    CHECK(std::abs(b.entropy() - e["entropy"].get<double>()) < 1e-12);
  }
  std::mt19937_64 rng(5);
  const Bingham b({-30, -8, -2}, test::random_basis(rng));
  const double h = -test::integrate_sphere([&](const Eigen::Vector4d& x) { return b.density(x) * b.log_density(x); });
  CHECK(std::abs(b.entropy() - h) < 1e-10);
}

TEST_CASE("KL divergence: reference values, a direct integral and Monte Carlo") {
  for (const auto& e : test::reference()["kl"]) {
    const Bingham p = reference_bingham(e["z1"], e["V1"]), q = reference_bingham(e["z2"], e["V2"]);
    CHECK(std::abs(kl_divergence(p, q) - e["KL12"].get<double>()) < 1e-10);
    CHECK(std::abs(kl_divergence(q, p) - e["KL21"].get<double>()) < 1e-10);
  }
  std::mt19937_64 rng(99);
  const Bingham p({-9, -3, -1}, test::random_basis(rng)), q({-4, -2, 0}, test::random_basis(rng));
  const double direct = test::integrate_sphere(
      [&](const Eigen::Vector4d& x) { return p.density(x) * (p.log_density(x) - q.log_density(x)); });
  CHECK(std::abs(kl_divergence(p, q) - direct) < 1e-10);
  CHECK(std::abs(kl_divergence(p, p)) < 1e-13);

  // Monte Carlo with uniform importance sampling: KL = E_u[(p/u)(log p - log q)], u = 1/(2 pi^2).
  // Critical value: 5 standard errors of the estimate (false-alarm probability ~6e-7).
  const int n = 400000;
  const double area = 2 * std::numbers::pi * std::numbers::pi;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector4d x = test::random_unit(rng);
    const double v = area * p.density(x) * (p.log_density(x) - q.log_density(x));
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / n);
  CHECK(std::abs(mean - kl_divergence(p, q)) < 5 * se);
}

TEST_CASE("product: reference values and pointwise B1 B2 = exp(log_integral) B12") {
  for (const auto& e : test::reference()["products"]) {
    const Bingham a = reference_bingham(e["z1"], e["V1"]), b = reference_bingham(e["z2"], e["V2"]);
    const BinghamProduct p = multiply(a, b);
    CHECK(std::abs(p.log_integral - e["log_integral"].get<double>()) < 1e-12);
    CHECK(std::abs(p.product.log_normalizer() - (e["logF_C"].get<double>() - e["shift"].get<double>())) < 1e-12);
  }
  std::mt19937_64 rng(3);
  for (int t = 0; t < 5; ++t) {
    const Bingham a({-40.0 * (t + 1), -7, -1}, test::random_basis(rng)), b({-3, -3, -0.5 * t}, test::random_basis(rng));
    const BinghamProduct p = multiply(a, b);
    for (int s = 0; s < 50; ++s) {
      const Eigen::Vector4d x = test::random_unit(rng);
      CHECK(a.log_density(x) + b.log_density(x) ==
            doctest::Approx(p.log_integral + p.product.log_density(x)).epsilon(1e-12).scale(1.0));
    }
    // log_integral against a direct integral of the pointwise product (moderate K only).
    if (t < 2) {
      const double direct = test::integrate_sphere([&](const Eigen::Vector4d& x) { return a.density(x) * b.density(x); }, 160, 160);
      CHECK(relative_error(std::exp(p.log_integral), direct) < 1e-9);
    }
  }
  // The uniform distribution is the identity of the normalized product, and Int B U = 1/(2 pi^2).
  const Bingham b({-20, -5, -1}, test::random_basis(rng));
  const BinghamProduct p = multiply(b, Bingham::uniform());
  CHECK((p.product.parameter_matrix() - b.parameter_matrix()).norm() < 1e-10);
  CHECK(std::abs(p.log_integral + std::log(2 * std::numbers::pi * std::numbers::pi)) < 1e-12);
}

TEST_CASE("from_parameter_matrix is invariant under A -> A + c I") {
  std::mt19937_64 rng(1);
  const Bingham b({-15, -2, -2}, test::random_basis(rng));
  const Bingham c = Bingham::from_parameter_matrix(b.parameter_matrix() + 3.5 * Eigen::Matrix4d::Identity());
  CHECK((c.parameter_matrix() - b.parameter_matrix()).norm() < 1e-12);
  CHECK(std::abs(c.log_normalizer() - b.log_normalizer()) < 1e-13);
  Eigen::Matrix4d asym = b.parameter_matrix();
  asym(0, 1) += 1;
  CHECK_THROWS_WITH_AS(Bingham::from_parameter_matrix(asym), doctest::Contains("not symmetric"), std::invalid_argument);
}

TEST_CASE("batch log-density (SIMD, float and double) agrees with the scalar form") {
  std::mt19937_64 rng(17);
  const Bingham b({-900, -480, -27}, test::random_basis(rng));
  const std::size_t n = 1003;  // not a multiple of any register width: the tail is exercised
  QuaternionArray<double> qd(n);
  QuaternionArray<float> qf(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector4d x = test::random_unit(rng);
    qd.set(i, Quaternion::from_wxyz(x));
    qf.set(i, Quaternionf(float(x[0]), float(x[1]), float(x[2]), float(x[3])));
  }
  std::vector<double> od(n);
  std::vector<float> of(n);
  b.log_density(qd.view(), od);
  b.log_density(qf.view(), of);
  // Bound of the kernel contract: 4 eps_T (sum |A_ij| + |log F|), plus float rounding of the input.
  const double scale = b.parameter_matrix().cwiseAbs().sum() + std::abs(b.log_normalizer());
  for (std::size_t i = 0; i < n; ++i) {
    const double exact = b.log_density(qd[i]);
    CHECK(std::abs(od[i] - exact) <= 4 * 2.3e-16 * scale);
    const Quaternionf f = qf[i];
    const double exact_f = b.log_density(Eigen::Vector4d(f.w, f.x, f.y, f.z));
    CHECK(std::abs(of[i] - exact_f) <= 4 * 1.2e-7 * scale);
  }
  std::vector<double> wrong(n - 1);
  CHECK_THROWS_AS(b.log_density(qd.view(), wrong), std::invalid_argument);
}
