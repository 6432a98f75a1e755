// Batch Bingham log-density kernel (kernels/src/bingham_kernel_simd.cpp) against (1) the library's
// scalar double reference, which is the contract in bingham_kernel.hpp, and (2) formulas
// evaluated here in long double: q^T A q from the matrix and sum_i k_i (v_i . q)^2 from the
// concentrations and basis, which never forms A at all.
#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/kernels/quaternion_batch.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using LD = long double;

constexpr std::size_t kSizes[] = {0, 1, 7, 8, 15, 16, 17, 1000, 1003};

/// Constant of the contract in bingham_kernel.hpp: |err| <= kContract * eps_T * (sum|A| + |log F|).
constexpr double kContract = 4;

template <class T>
constexpr double eps() {
  return std::numeric_limits<T>::epsilon();
}

using bmm::test::random_basis;

struct Case {
  Eigen::Vector3d kappa;  // k1, k2, k3 <= 0 (k4 = 0)
  Eigen::Matrix4d V;
  Eigen::Matrix4d A;
  double log_F;
  bool from_kappa;  // A = V diag(k, 0) V^T (else: a random non-symmetric A)
};

/// Concentrations log-uniform in [-1e5, -1] (the tested range of the models), or a random
/// non-symmetric A with entries up to 1e4 in size; log F is a free offset for the kernel.
Case random_case(std::mt19937_64& rng, bool from_kappa) {
  std::uniform_real_distribution<double> log10_k(0, 5), u(-1, 1), log_f(-20, 5);
  Case c;
  c.from_kappa = from_kappa;
  c.V = random_basis(rng);
  for (int i = 0; i < 3; ++i) c.kappa[i] = -std::pow(10.0, log10_k(rng));
  if (from_kappa) {
    Eigen::Vector4d z(c.kappa[0], c.kappa[1], c.kappa[2], 0);
    c.A = c.V * z.asDiagonal() * c.V.transpose();
  } else {
    const double scale = std::pow(10.0, 4 * (u(rng) + 1) / 2);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) c.A(i, j) = scale * u(rng);
  }
  c.log_F = log_f(rng);
  return c;
}

template <class T>
bmm::QuaternionArray<T> random_quaternions(std::size_t n, std::mt19937_64& rng, const Case& c) {
  std::normal_distribution<double> g;
  bmm::QuaternionArray<T> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector4d v(g(rng), g(rng), g(rng), g(rng));
    // Every fourth point close to the mode v4, where log B is near -log F and large terms cancel.
    if (i % 4 == 0) v = c.V.col(3) + 1e-3 * v;
    v.normalize();
    q.set(i, {T(v[0]), T(v[1]), T(v[2]), T(v[3])});
  }
  return q;
}

/// sum_i k_i (v_i . q)^2 - log F in long double (the Bingham form of eq. 4, without A).
template <class T>
LD bingham_form(const Case& c, const bmm::QuaternionT<T>& q) {
  LD s = 0;
  for (int i = 0; i < 3; ++i) {
    const LD d =
        LD(c.V(0, i)) * q.w + LD(c.V(1, i)) * q.x + LD(c.V(2, i)) * q.y + LD(c.V(3, i)) * q.z;
    s += LD(c.kappa[i]) * d * d;
  }
  return s - c.log_F;
}

/// q^T A q - log F in long double with the full matrix.
template <class T>
LD quadratic_form(const Eigen::Matrix4d& A, double log_F, const bmm::QuaternionT<T>& q) {
  const LD v[4] = {q.w, q.x, q.y, q.z};
  LD s = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) s += LD(A(i, j)) * v[i] * v[j];
  return s - log_F;
}

}  // namespace

TEST_CASE_TEMPLATE(
    "bingham_log_density: SIMD kernel within the stated bound of the double reference", T, float,
    double) {
  std::mt19937_64 rng(1234567);
  double worst = 0, worst_exact = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Case c = random_case(rng, trial % 4 != 3);
    const double scale = c.A.cwiseAbs().sum() + std::abs(c.log_F);
    const auto coefficients =
        bmm::QuadraticFormCoefficients<T>::from_parameter_matrix(c.A, c.log_F);
    for (std::size_t n : kSizes) {
      CAPTURE(trial);
      CAPTURE(n);
      // Views from an offset into bigger arrays: arbitrary alignment of the input and the output.
      const std::size_t off = trial % 3;
      const auto storage = random_quaternions<T>(n + off, rng, c);
      const auto q = storage.view().subspan(off, n);
      std::vector<T> out_storage(n + 2 * off);
      const std::span<T> out = std::span<T>(out_storage).subspan(2 * off, n);
      std::vector<double> ref(n);

      bmm::bingham_log_density(coefficients, q, out);
      bmm::bingham_log_density_reference(c.A, c.log_F, q, std::span<double>(ref));
      for (std::size_t i = 0; i < n; ++i) {
        const double e = std::abs(double(out[i]) - ref[i]);
        worst = std::max(worst, e / (eps<T>() * scale));
        REQUIRE(e <= kContract * eps<T>() * scale);
        // The reference itself, against long double formulas written here.
        const LD quad = quadratic_form(c.A, c.log_F, q[i]);
        worst_exact =
            std::max(worst_exact, double(std::abs(LD(out[i]) - quad)) / (eps<T>() * scale));
        REQUIRE(std::abs(LD(out[i]) - quad) <= kContract * eps<T>() * scale);
        REQUIRE(std::abs(LD(ref[i]) - quad) <= 4 * eps<double>() * scale);
        if (c.from_kappa) REQUIRE(std::abs(bingham_form(c, q[i]) - quad) <= 1e-13L * scale);
      }
    }
  }
  MESSAGE(std::string(sizeof(T) == 4 ? "float" : "double")
          << ": max |err| in units of eps_T (sum|A_ij| + |log F|): vs the double reference "
          << worst << ", vs long double " << worst_exact);
}

TEST_CASE("QuadraticFormCoefficients: monomial layout and validation") {
  Eigen::Matrix4d A;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) A(i, j) = 10 * i + j;  // distinct entries, non-symmetric
  const auto k = bmm::QuadraticFormCoefficients<double>::from_parameter_matrix(A, 2.5);
  // Diagonal, then the symmetrized off-diagonals in the order wx, wy, wz, xy, xz, yz.
  CHECK(k.c[0] == A(0, 0));
  CHECK(k.c[3] == A(3, 3));
  CHECK(k.c[4] == 0.5 * (A(0, 1) + A(1, 0)));
  CHECK(k.c[6] == 0.5 * (A(0, 3) + A(3, 0)));
  CHECK(k.c[9] == 0.5 * (A(2, 3) + A(3, 2)));
  CHECK(k.offset == -2.5);
  // Each basis quaternion e_i picks out A_ii; (e_i + e_j)/sqrt2 picks (A_ii + A_jj)/2 + sym(A)_ij.
  bmm::QuaternionArray<double> q(2);
  q.set(0, {0, 0, 1, 0});
  q.set(1, {0, std::sqrt(0.5), 0, std::sqrt(0.5)});
  std::vector<double> out(2);
  bmm::bingham_log_density(k, q, std::span<double>(out));
  CHECK(out[0] == doctest::Approx(A(2, 2) - 2.5).epsilon(1e-15));
  CHECK(
      out[1] ==
      doctest::Approx(0.5 * (A(1, 1) + A(3, 3)) + 0.5 * (A(1, 3) + A(3, 1)) - 2.5).epsilon(1e-14));

  Eigen::Matrix4d bad = A;
  bad(2, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(bmm::QuadraticFormCoefficients<float>::from_parameter_matrix(bad, 0),
                  std::invalid_argument);
  CHECK_THROWS_AS(bmm::QuadraticFormCoefficients<float>::from_parameter_matrix(A, INFINITY),
                  std::invalid_argument);
}

TEST_CASE("bingham_log_density: mismatched sizes are rejected with the sizes named") {
  const auto k =
      bmm::QuadraticFormCoefficients<float>::from_parameter_matrix(Eigen::Matrix4d::Identity(), 0);
  bmm::QuaternionArray<float> q(9);
  std::vector<float> out(8);
  try {
    bmm::bingham_log_density(k, q, std::span<float>(out));
    FAIL("no exception");
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    CHECK(what.find("bingham_log_density") != std::string::npos);
    CHECK(what.find('8') != std::string::npos);
    CHECK(what.find('9') != std::string::npos);
  }
  std::vector<double> ref(8);
  CHECK_THROWS_AS(bmm::bingham_log_density_reference(Eigen::Matrix4d::Identity(), 0, q.view(),
                                                     std::span<double>(ref)),
                  std::invalid_argument);
}

TEST_CASE_TEMPLATE("bingham_log_density_rows: the SoA kernel's bits from row-major records, and the unit band's verdict",
                   T, float, double) {
  std::mt19937_64 rng(77);
  for (int trial = 0; trial < 8; ++trial) {
    const Case c = random_case(rng, trial % 4 != 3);
    const auto coefficients = bmm::QuadraticFormCoefficients<T>::from_parameter_matrix(c.A, c.log_F);
    for (std::size_t n : kSizes) {
      CAPTURE(trial);
      CAPTURE(n);
      // Rows from an offset into a bigger array: any alignment.
      const std::size_t off = trial % 3;
      const auto q = random_quaternions<T>(n, rng, c);
      std::vector<T> storage(4 * n + off);
      T* rows = storage.data() + off;
      for (std::size_t i = 0; i < n; ++i) {
        const auto e = q.view()[i];
        rows[4 * i] = e.w, rows[4 * i + 1] = e.x, rows[4 * i + 2] = e.y, rows[4 * i + 3] = e.z;
      }
      std::vector<T> expected(n), got(n);
      bmm::bingham_log_density(coefficients, q.view(), std::span<T>(expected));
      REQUIRE(bmm::bingham_log_density_rows(coefficients, rows, std::span<T>(got)));
      for (std::size_t i = 0; i < n; ++i) REQUIRE(got[i] == expected[i]);
      // One bad row at each position (every lane of a register and the tail): refused, and the
      // other rows' values still written.
      for (std::size_t bad = 0; bad < n; bad += (n > 40 ? 97 : 1)) {
        for (const T v : {std::numeric_limits<T>::quiet_NaN(), std::numeric_limits<T>::infinity(), T(0), T(2)}) {
          std::vector<T> r(rows, rows + 4 * n);
          if (v == T(0)) std::fill_n(r.begin() + 4 * bad, 4, T(0));
          else r[4 * bad + bad % 4] = v;
          std::fill(got.begin(), got.end(), T(-1));
          REQUIRE_FALSE(bmm::bingham_log_density_rows(coefficients, r.data(), std::span<T>(got)));
          for (std::size_t i = 0; i < n; ++i)
            if (i != bad) REQUIRE(got[i] == expected[i]);
        }
        std::vector<T> r(rows, rows + 4 * n);  // |q| = 1 + 3e-6: just outside the tolerance
        for (std::size_t k = 0; k < 4; ++k) r[4 * bad + k] *= T(1 + 3 * bmm::kUnitNormTolerance);
        REQUIRE_FALSE(bmm::bingham_log_density_rows(coefficients, r.data(), std::span<T>(got)));
      }
    }
  }
  // Output overlapping the rows is refused.
  const auto k = bmm::QuadraticFormCoefficients<T>::from_parameter_matrix(Eigen::Matrix4d::Identity(), 0);
  std::vector<T> buffer(40, T(0.5));
  CHECK_THROWS_AS(bmm::bingham_log_density_rows(k, buffer.data(), std::span<T>(buffer.data() + 4, 8)),
                  std::invalid_argument);
}
