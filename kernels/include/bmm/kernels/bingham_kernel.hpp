#pragma once
// Batch Bingham log-density (paper eq. 4): for unit quaternions q = (w, x, y, z),
//
//   log B(q) = q^T A q - log F,    A = V diag(k1, k2, k3, 0) V^T  (any finite 4 x 4 A works;
//                                  only its symmetric part (A + A^T) / 2 enters q^T A q),
//
// expanded into the 10 monomials of a quadratic form in 4 variables,
//
//   q^T A q = c0 w^2 + c1 x^2 + c2 y^2 + c3 z^2
//           + c4 2wx + c5 2wy + c6 2wz + c7 2xy + c8 2xz + c9 2yz,
//
// c0..c3 = A_ww, A_xx, A_yy, A_zz and c4..c9 = the symmetrized off-diagonal entries, so one
// density costs 10 multiply-adds with no 4 x 4 matrix in the loop.
//
// Numeric contract of bingham_log_density (T = float or double, explicitly vectorized; the SIMD
// code is in bingham_kernel_simd.cpp):
//
//   |out - bingham_log_density_reference(A, log F)| <= 4 * eps_T * (sum_ij |A_ij| + |log F|)
//
// for |q| <= 1 (unit quaternions rounded to T) and any A with finite entries; eps_T is the
// machine epsilon of T (1.19e-7 float, 2.22e-16 double). The error is absolute: rounding the
// coefficients to T and each multiply-add cost at most eps_T times the size of the terms, and
// the terms are at most |A_ij| |q_i| |q_j|. So relative accuracy is lost where log B is small
// next to the |A_ij| (near the mode of a concentrated Bingham), as with any evaluation in T.
// Measured maxima of |err| / (eps_T (sum |A_ij| + |log F|)) over 3000 random cases, 6.3 million
// points (concentrations log-uniform in [-1e5, -1], random bases, a quarter of the points within
// 1e-3 of the mode, also non-symmetric A up to 1e4): float 1.25 (AVX-512, fused multiply-adds)
// and 1.30 (SSE2, BMM_NATIVE=OFF, no FMA); double 2.42 against the double reference in both
// builds, 1.15 against a long double evaluation (the rest is the reference's own rounding).
// tests/test_bingham_kernel.cpp checks the bound on 40 of those cases at every tail length.
#include "bmm/kernels/soa.hpp"

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace bmm {

/// The 10 monomial coefficients of q^T A q (order w^2, x^2, y^2, z^2, 2wx, 2wy, 2wz, 2xy, 2xz,
/// 2yz) and offset = -log F, rounded to T. Plain data: safe to pass across the library boundary.
template <class T>
struct QuadraticFormCoefficients {
  T c[10] = {};
  T offset = 0;

  /// From A (any finite 4 x 4, rows and columns in (w, x, y, z) order; its symmetric part is used)
  /// and log F (finite). Throws std::invalid_argument naming the offending entry otherwise.
  /// Inline (reads A in the caller's translation unit): see the note in quaternion_batch.hpp on
  /// Eigen types and the library boundary.
  static QuadraticFormCoefficients from_parameter_matrix(const Eigen::Matrix4d& A, double log_F) {
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        if (!std::isfinite(A(i, j)))
          throw std::invalid_argument("bmm::QuadraticFormCoefficients: A(" + std::to_string(i) +
                                      ", " + std::to_string(j) + ") = " + std::to_string(A(i, j)) +
                                      ", expected a finite value");
    if (!std::isfinite(log_F))
      throw std::invalid_argument("bmm::QuadraticFormCoefficients: log_F = " +
                                  std::to_string(log_F) + ", expected a finite value");
    QuadraticFormCoefficients k;
    for (int i = 0; i < 4; ++i) k.c[i] = static_cast<T>(A(i, i));
    // Symmetrize in double, then round once to T.
    const int pairs[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
    for (int p = 0; p < 6; ++p) {
      const int i = pairs[p][0], j = pairs[p][1];
      k.c[4 + p] = static_cast<T>(0.5 * (A(i, j) + A(j, i)));
    }
    k.offset = static_cast<T>(-log_F);
    return k;
  }
};

/// out[i] = log B(q[i]) = q[i]^T A q[i] - log F, SIMD in T (contract above). Sizes of q's four
/// components and of out must match (std::invalid_argument otherwise); any n, any alignment.
/// Unchecked (per-sample hot path): q[i] is taken as unit; a NaN or Inf q[i] gives a non-finite out[i].
template <class T>
void bingham_log_density(const QuadraticFormCoefficients<T>& coefficients,
                         std::type_identity_t<QuaternionSpan<T>> q,
                         std::type_identity_t<std::span<T>> out);

/// The same for row-major records (a numpy (N, 4) array): out[i] = log B(q_i) for the n = out.size()
/// quaternions q_i = (rows[4i], rows[4i + 1], rows[4i + 2], rows[4i + 3]), deinterleaved in registers
/// (no structure-of-arrays copy); the bits of bingham_log_density on the same quaternions. Also checks
/// them on the way: returns whether every |q_i|^2 lies in the unit band (from_rows' rule in
/// quaternion_batch.hpp), false for a row outside it, NaN and infinity included; out is complete
/// either way. `rows` (4n values) must not overlap `out` (std::invalid_argument).
template <class T>
bool bingham_log_density_rows(const QuadraticFormCoefficients<T>& coefficients, const T* rows,
                              std::type_identity_t<std::span<T>> out);

/// Scalar double reference: out[i] = sum_ij A_ij q_i q_j - log_F with q converted to double and
/// the full (unsymmetrized) 4 x 4 double sum, no SIMD. For tests and benchmarks. Inline for the
/// same reason as from_parameter_matrix.
template <class T>
void bingham_log_density_reference(const Eigen::Matrix4d& A, double log_F, QuaternionSpan<T> q,
                                   std::span<double> out) {
  const std::size_t n = q.w.size();
  if (q.x.size() != n || q.y.size() != n || q.z.size() != n || out.size() != n)
    throw std::invalid_argument("bmm::bingham_log_density_reference: sizes w=" + std::to_string(n) +
                                " x=" + std::to_string(q.x.size()) + " y=" +
                                std::to_string(q.y.size()) + " z=" + std::to_string(q.z.size()) +
                                " out=" + std::to_string(out.size()) + ", expected all equal");
  double a[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) a[i][j] = A(i, j);
  for (std::size_t k = 0; k < n; ++k) {
    const double v[4] = {double(q.w[k]), double(q.x[k]), double(q.y[k]), double(q.z[k])};
    double s = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) s += a[i][j] * v[i] * v[j];
    out[k] = s - log_F;
  }
}

}  // namespace bmm
