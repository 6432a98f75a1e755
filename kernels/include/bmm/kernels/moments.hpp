#pragma once
// Weighted second moments of quaternions: the sufficient statistics of a Bingham fit (the scatter
// matrix sum f x x^T, paper Sec. III) and of the fits' inlier tallies.
#include "bmm/kernels/soa.hpp"

#include <array>
#include <cstddef>

namespace bmm {

/// Running sums over samples x_i = (w, x, y, z) with weights f_i:
///   weight = sum f,  squares = sum f^2,  count = #{f > 0},
///   s = sum f (ww, wx, wy, wz, xx, xy, xz, yy, yz, zz)  (the upper triangle of sum f x x^T).
struct SecondMomentSums {
  double weight = 0;
  double squares = 0;
  std::array<double, 10> s{};
  std::size_t count = 0;
};

/// Adds the weighted monomials of q[i] with weights f[i], i < q.size(), to `m`. Unchecked (a hot
/// path of the fitters): f holds q.size() values. SIMD: each register accumulates its lanes, which
/// are added in lane order at the end, so the sums are deterministic for one SIMD target and differ
/// between targets (register widths, fused multiply-adds) by rounding: relative 1e-15 n for n
/// samples of weights of one magnitude (tests/test_moments.cpp).
void accumulate_second_moments(QuaternionSpan<double> q, const double* f, SecondMomentSums& m);

}  // namespace bmm
