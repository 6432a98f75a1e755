// Cyclic Jacobi over SIMD lanes (contract in bmm/kernels/symmetric_eigen.hpp).
#include "bmm/kernels/symmetric_eigen.hpp"

#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <cstddef>

namespace bmm::BMM_SIMD_NS {
namespace {

using Batch = xsimd::batch<double>;

/// Up to Batch::size matrices (count >= 1), one per lane.
[[gnu::noinline]] void eigenvalues_lanes(const double* const* M, std::size_t count, double* out) {
  constexpr std::size_t L = Batch::size;
  constexpr int sym[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};
  alignas(64) double buffer[10][L];
  for (std::size_t l = 0; l < L; ++l) {
    const double* m = M[l < count ? l : 0];  // unused lanes repeat the first matrix
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) buffer[sym[i][j]][l] = m[i + 4 * j];  // (i, j), column-major
  }
  Batch a[10];
  for (int e = 0; e < 10; ++e) a[e] = Batch::load_aligned(buffer[e]);
  constexpr double eps2 = 1e-32;
  // Each sweep visits the six pairs as three pairs of disjoint rotations, which do not depend on
  // each other: their divisions and square roots overlap.
  constexpr int order[6][2] = {{0, 1}, {2, 3}, {0, 2}, {1, 3}, {0, 3}, {1, 2}};
  const Batch zero(0.0), one(1.0);
  for (int sweep = 0; sweep < 20; ++sweep) {
    auto rotated = zero != zero;  // all false
    for (const auto& pq : order) {
      const int p = pq[0], q = pq[1];
      Batch& app = a[sym[p][p]];
      Batch& aqq = a[sym[q][q]];
      Batch& apq_ref = a[sym[p][q]];
      const Batch apq = apq_ref;
      const auto skip = (apq == zero) | (apq * apq <= eps2 * xsimd::abs(app * aqq));
      if (xsimd::all(skip)) continue;
      rotated = rotated | !skip;
      const Batch theta = (aqq - app) / (2.0 * apq);
      const Batch t_raw = xsimd::select(theta >= zero, one, -one) / (xsimd::abs(theta) + xsimd::sqrt(theta * theta + 1.0));
      const Batch t = xsimd::select(skip, zero, t_raw);
      const Batch c_raw = 1.0 / xsimd::sqrt(t * t + 1.0);
      const Batch c = xsimd::select(skip, one, c_raw), s = xsimd::select(skip, zero, t * c_raw);
      app = app - t * apq;
      aqq = aqq + t * apq;
      apq_ref = xsimd::select(skip, apq, zero);
      for (int r = 0; r < 4; ++r) {
        if (r == p || r == q) continue;
        Batch& arp = a[sym[r][p]];
        Batch& arq = a[sym[r][q]];
        const Batch x = arp, y = arq;
        arp = c * x - s * y;
        arq = s * x + c * y;
      }
    }
    if (!xsimd::any(rotated)) break;
  }
  alignas(64) double diag[4][L];
  for (int i = 0; i < 4; ++i) a[sym[i][i]].store_aligned(diag[i]);
  for (std::size_t l = 0; l < count; ++l) {
    double e[4] = {diag[0][l], diag[1][l], diag[2][l], diag[3][l]};
    std::sort(e, e + 4);
    std::copy(e, e + 4, out + 4 * l);
  }
}

}  // namespace

void eigenvalues_symmetric_4x4(const double* const* matrices, std::size_t count, double* eigenvalues) {
  constexpr std::size_t L = Batch::size;
  for (std::size_t k = 0; k < count; k += L)
    eigenvalues_lanes(matrices + k, std::min(L, count - k), eigenvalues + 4 * k);
}

}  // namespace bmm::BMM_SIMD_NS
