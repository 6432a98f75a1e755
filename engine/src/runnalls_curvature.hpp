#pragma once
// Private to the Runnalls reducer: the curvature lower bound on a pair's merge cost (reduction.hpp),
// in SIMD over structure-of-arrays fields, for every pair of the key table. Inline: the table's
// construction and every merge run it over rows of partners.
#include <xsimd/xsimd.hpp>

#include <Eigen/Core>

#include <cstddef>
#include <limits>

namespace bmm::reduction_impl {

using Batch = xsimd::batch<double>;

/// The curvature lower bound of the header, W pi (1 - pi) |D|^4 / (2 tr(N^T N S(tbar))), with
/// E = D, u near the top eigenvector of S(tbar) (one power step from the heavier mode; any unit u is
/// valid), c = u^T D u and N = (D - c I) + u (Mu)^T - (Mu) u^T (so N u = 0 and x^T N x = x^T D x - c);
/// 0 where it is not a positive finite number. One component against Batch::size partners at once
/// (structure of arrays, one register per field, rather than 4 x 4 matrix code). Per slot the fields are: the weight, the ten entries of the scatter S
/// (00 01 02 03 11 12 13 22 23 33) and the mode.
constexpr int kCurvatureFields = 15;

inline Batch curvature_lanes(const Batch (&i)[kCurvatureFields], const Batch (&j)[kCurvatureFields]) {
  // Symmetric 4 x 4 entry (r, c) from the ten stored ones.
  constexpr int sym[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};
  const Batch wi = i[0], wj = j[0];
  const Batch W = wi + wj;
  const Batch pi = wi / W;
  const Batch pq = (wi / W) * (wj / W);
  Batch D[10], Sb[10];
  const Batch tbar = (1.0 + pi) / 3.0;
  for (int e = 0; e < 10; ++e) {
    D[e] = i[1 + e] - j[1 + e];
    Sb[e] = (1.0 - tbar) * j[1 + e] + tbar * i[1 + e];
  }
  const Batch d2 = D[0] * D[0] + D[4] * D[4] + D[7] * D[7] + D[9] * D[9] +
                   2.0 * (D[1] * D[1] + D[2] * D[2] + D[3] * D[3] + D[5] * D[5] + D[6] * D[6] + D[8] * D[8]);
  const auto heavier_i = wi >= wj;
  Batch u[4];
  for (int r = 0; r < 4; ++r) u[r] = xsimd::select(heavier_i, i[11 + r], j[11 + r]);
  {  // one power step
    Batch v[4];
    for (int r = 0; r < 4; ++r) v[r] = Sb[sym[r][0]] * u[0] + Sb[sym[r][1]] * u[1] + Sb[sym[r][2]] * u[2] + Sb[sym[r][3]] * u[3];
    const Batch norm = xsimd::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    const auto ok = norm > 0.0;
    for (int r = 0; r < 4; ++r) u[r] = xsimd::select(ok, v[r] / norm, u[r]);
  }
  Batch Du[4];
  for (int r = 0; r < 4; ++r) Du[r] = D[sym[r][0]] * u[0] + D[sym[r][1]] * u[1] + D[sym[r][2]] * u[2] + D[sym[r][3]] * u[3];
  const Batch c = u[0] * Du[0] + u[1] * Du[1] + u[2] * Du[2] + u[3] * Du[3];
  Batch Mu[4];
  for (int r = 0; r < 4; ++r) Mu[r] = Du[r] - c * u[r];
  Batch N[4][4];
  for (int r = 0; r < 4; ++r)
    for (int q = 0; q < 4; ++q) N[r][q] = D[sym[r][q]] + u[r] * Mu[q] - Mu[r] * u[q] - (r == q ? c : Batch(0.0));
  Batch v(0.0);  // tr(N S N^T) = sum_rq (N S)_rq N_rq
  for (int r = 0; r < 4; ++r)
    for (int q = 0; q < 4; ++q)
      v += (N[r][0] * Sb[sym[0][q]] + N[r][1] * Sb[sym[1][q]] + N[r][2] * Sb[sym[2][q]] + N[r][3] * Sb[sym[3][q]]) * N[r][q];
  const Batch bound = W * pq * 0.5 * d2 * d2 / v;
  const auto valid = (W > 0.0) & (d2 > 0.0) & (v > 0.0) & (bound >= 0.0) & (bound < std::numeric_limits<double>::infinity());
  return xsimd::select(valid, bound, Batch(0.0));
}

/// curvature_lanes of component `a` (fields at stride `a_stride`) against `count` partners whose
/// fields are contiguous (field f of partner k at partners[f * stride + k]); the bounds into out[k].
/// The tail goes through a padded copy (lanes past the end repeat partner 0), so every partner
/// takes the same instructions.
inline void curvature_bounds(const double* a, std::size_t a_stride, const double* partners, std::size_t stride, std::size_t count,
                      double* out) {
  constexpr std::size_t L = Batch::size;
  Batch fa[kCurvatureFields], fb[kCurvatureFields];
  for (int f = 0; f < kCurvatureFields; ++f) fa[f] = Batch(a[f * a_stride]);
  std::size_t k = 0;
  for (; k + L <= count; k += L) {
    for (int f = 0; f < kCurvatureFields; ++f) fb[f] = Batch::load_unaligned(partners + f * stride + k);
    curvature_lanes(fa, fb).store_unaligned(out + k);
  }
  if (k == count) return;
  alignas(64) double buffer[L];
  for (int f = 0; f < kCurvatureFields; ++f) {
    for (std::size_t l = 0; l < L; ++l) buffer[l] = partners[f * stride + (k + l < count ? k + l : 0)];
    fb[f] = Batch::load_aligned(buffer);
  }
  curvature_lanes(fa, fb).store_aligned(buffer);
  for (std::size_t l = 0; k + l < count; ++l) out[k + l] = buffer[l];
}

/// The fields of curvature_lanes for one component.
inline void curvature_fields(double w, const Eigen::Matrix4d& S, const Eigen::Vector4d& mode, double* f, std::size_t stride) {
  const double v[kCurvatureFields] = {w,       S(0, 0), S(0, 1), S(0, 2), S(0, 3), S(1, 1), S(1, 2), S(1, 3),
                                      S(2, 2), S(2, 3), S(3, 3), mode[0], mode[1], mode[2], mode[3]};
  for (int k = 0; k < kCurvatureFields; ++k) f[k * stride] = v[k];
}

}  // namespace bmm::reduction_impl
