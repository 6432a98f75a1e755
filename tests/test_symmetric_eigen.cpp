// eigenvalues_symmetric_4x4 (bmm/kernels/symmetric_eigen.hpp) against a scalar double reference
// (Eigen::SelfAdjointEigenSolver), for counts around the SIMD widths (2/4/8 lanes: every tail
// length), and the lane independence its contract states (the same bits alone or among others).
#include "bmm/kernels/symmetric_eigen.hpp"

#include <doctest/doctest.h>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

namespace {

/// A random symmetric matrix: Q diag(lambda) Q^T with Q a random rotation and eigenvalues spread
/// over `decades` orders of magnitude (positive semi-definite when psd), or a general one.
Eigen::Matrix4d random_symmetric(std::mt19937_64& rng, bool psd, double decades) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Eigen::Matrix4d G;
  for (int i = 0; i < 16; ++i) G.data()[i] = normal(rng);
  const Eigen::HouseholderQR<Eigen::Matrix4d> qr(G);
  const Eigen::Matrix4d Q = qr.householderQ();
  Eigen::Vector4d lambda;
  for (int i = 0; i < 4; ++i) {
    lambda[i] = std::pow(10.0, -decades * uniform(rng));
    if (!psd && uniform(rng) < 0.5) lambda[i] = -lambda[i];
  }
  Eigen::Matrix4d M = Q * lambda.asDiagonal() * Q.transpose();
  return 0.5 * (M + M.transpose());
}

std::vector<Eigen::Vector4d> kernel(const std::vector<Eigen::Matrix4d>& m) {
  std::vector<const double*> p;
  for (const auto& x : m) p.push_back(x.data());
  std::vector<double> out(4 * m.size(), -1.0);
  bmm::eigenvalues_symmetric_4x4(p.data(), p.size(), out.data());
  std::vector<Eigen::Vector4d> e(m.size());
  for (std::size_t k = 0; k < m.size(); ++k) e[k] = Eigen::Vector4d(out[4 * k], out[4 * k + 1], out[4 * k + 2], out[4 * k + 3]);
  return e;
}

}  // namespace

TEST_CASE("eigenvalues_symmetric_4x4 matches the scalar reference within 1e-13 of the spectral norm") {
  std::mt19937_64 rng(18);
  for (const std::size_t count : {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 33}) {
    for (const bool psd : {true, false}) {
      std::vector<Eigen::Matrix4d> m;
      for (std::size_t k = 0; k < count; ++k) m.push_back(random_symmetric(rng, psd, psd ? 12.0 : 3.0));
      const auto e = kernel(m);
      for (std::size_t k = 0; k < count; ++k) {
        const Eigen::Vector4d ref = Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(m[k], Eigen::EigenvaluesOnly).eigenvalues();
        const double scale = ref.cwiseAbs().maxCoeff();
        CAPTURE(count);
        CAPTURE(k);
        CHECK(std::is_sorted(e[k].data(), e[k].data() + 4));
        CHECK((e[k] - ref).cwiseAbs().maxCoeff() <= 1e-13 * scale);
      }
    }
  }
}

TEST_CASE("eigenvalues_symmetric_4x4 is exact on diagonal matrices and keeps tiny eigenvalues of PSD ones") {
  Eigen::Matrix4d D = Eigen::Vector4d(3.0, -1.0, 0.0, 1e-300).asDiagonal();
  const auto e = kernel({D});
  CHECK(e[0] == Eigen::Vector4d(-1.0, 0.0, 1e-300, 3.0));
  // A PSD matrix with eigenvalues 1 and 1e-12: the smallest to 2% (the rounding of P alone moves it by ~1e-16).
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix4d M = random_symmetric(rng, true, 3.0);  // only its eigenvectors are used
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> s(M);
    const Eigen::Vector4d lambda(1e-12, 2e-12, 0.5, 1.0);
    const Eigen::Matrix4d P = s.eigenvectors() * lambda.asDiagonal() * s.eigenvectors().transpose();
    const auto k = kernel({0.5 * (P + P.transpose())});
    CHECK(std::abs(k[0][0] - 1e-12) <= 2e-14);
  }
}

TEST_CASE("eigenvalues_symmetric_4x4 gives each matrix the same bits alone and among others") {
  std::mt19937_64 rng(3);
  std::vector<Eigen::Matrix4d> m;
  for (int k = 0; k < 21; ++k) m.push_back(random_symmetric(rng, k % 2 == 0, 8.0));
  const auto together = kernel(m);
  std::vector<Eigen::Matrix4d> reversed(m.rbegin(), m.rend());
  const auto backwards = kernel(reversed);
  for (std::size_t k = 0; k < m.size(); ++k) {
    const auto alone = kernel({m[k]});
    CHECK(alone[0] == together[k]);
    CHECK(backwards[m.size() - 1 - k] == together[k]);
  }
  kernel({});  // count 0: nothing read or written
}
