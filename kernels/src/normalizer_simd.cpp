// Bingham normalization constant on S^3 by inverse Laplace transform on a Talbot contour.
//
// Method. For lambda_i = -z_i >= 0 the Gaussian integral over R^4 splits into radius and sphere:
//
//   Int_{R^4} exp(-sum_i lambda_i y_i^2 - s|y|^2) dy = prod_i sqrt(pi / (s + lambda_i))
//                                                    = 1/2 Int_0^inf e^{-s r} r F(-r lambda) dr,
//
// so r F(-r lambda) is 2 pi^2 times the inverse Laplace transform of
// G(s) = prod_{i=1..4} (s + lambda_i)^{-1/2}, and at r = 1:
//
//   F(z) = 2 pi^2 (1 / 2 pi i) Int_Bromwich e^s G(s) ds.
//
// G is analytic off the cut (-inf, 0] (every branch point -lambda_i is real and <= 0), which is
// exactly the case Talbot's method handles with geometric convergence. We deform the Bromwich line
// onto Weideman's optimized contour s(th) = N (mu th cot(nu th) + sigma + i beta th), th in (-pi, pi)
// (J.A.C. Weideman, "Optimizing Talbot's contours for the inversion of the Laplace transform",
// SIAM J. Numer. Anal. 44 (2006)), and apply the midpoint rule with N nodes. The integrand at -th is
// minus the conjugate of that at th, so only the N/2 nodes in (0, pi) are evaluated:
//
//   F(z) ~= 2 pi^2 (2/N) sum_k Im( e^{s_k} s'_k G(s_k) ).
//
// Derivatives come from the same nodes: dG/dz_i = G / (2 (s + lambda_i)), and the second derivatives
// carry 1 / (4 (s+lambda_i)(s+lambda_j)) (i != j) or 3 / (4 (s+lambda_i)^2). Nothing depends on the
// size of the lambda_i: no table, no range limit, no overflow (G is O(lambda^-3/2) where F is).
//
// Accuracy (measured against the 30-digit reference grid of tests/data and closed forms down to
// z = -1e12): N = 28 gives |dF/F| <= 2.3e-14 and |d(dlogF)/dlogF| <= 1e-12; fewer nodes lose
// discretization accuracy, more nodes lose to rounding (the terms grow like e^{0.17 N}).
//
// Branches: (s + lambda_i)^{-1/2} is the principal branch of each factor. For Im s > 0 every
// arg(s + lambda_i) lies in (0, pi), so the product of a pair has its half-argument in (0, pi): take
// the principal square root of the pair's product and flip its sign if its imaginary part is negative.
//
// SIMD: the 14 nodes are evaluated Batch::size at a time in registers (two AVX-512 blocks), log F,
// gradient and Hessian together; the nodes past the 14th repeat the last with weight 0.
#include "bmm/kernels/normalizer.hpp"

#include "format_number.hpp"

#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <stdexcept>

#include <xsimd/xsimd.hpp>

namespace bmm::BMM_SIMD_NS {
namespace {

using cplx = std::complex<double>;

constexpr int kTalbotNodes = 28;
constexpr int kHalfNodes = kTalbotNodes / 2;

// Contour nodes s_k and weights e^{s_k} s'_k (2/N) for th_k = (k + 1/2) 2 pi / N in (0, pi).
struct TalbotContour {
  std::array<cplx, kHalfNodes> s;
  std::array<cplx, kHalfNodes> weight;
  TalbotContour() {
    constexpr double mu = 0.5017, nu = 0.6407, sigma = -0.6122, beta = 0.2645;
    constexpr double n = kTalbotNodes;
    for (int k = 0; k < kHalfNodes; ++k) {
      const double th = (k + 0.5) * 2.0 * std::numbers::pi / n;
      const double cot = 1.0 / std::tan(nu * th);
      const double sn = std::sin(nu * th);
      s[k] = n * cplx(mu * th * cot + sigma, beta * th);
      const cplx ds = n * cplx(mu * cot - mu * nu * th / (sn * sn), beta);
      weight[k] = std::exp(s[k]) * ds * (2.0 / n);
    }
  }
};

const TalbotContour& contour() {
  static const TalbotContour c;
  return c;
}

void check_concentrations(const Eigen::Vector3d& kappa) {
  for (int i = 0; i < 3; ++i) {
    if (!(kappa[i] >= kMinConcentration && kappa[i] <= 0)) {  // also false for NaN
      throw std::invalid_argument("Bingham normalizer: concentration k" + std::to_string(i + 1) + " = " +
                                  detail::format_number(kappa[i]) +
                                  " is invalid: every concentration must be <= 0 (and >= " +
                                  detail::format_number(kMinConcentration, 3) + ")");
    }
  }
}

constexpr double kTwoPiSquared = 2.0 * std::numbers::pi * std::numbers::pi;

// F > 0 always holds in the accepted range; never let a NaN escape if that were ever violated.
double log_of_positive(double F) {
  if (!(F > 0 && F < INFINITY)) throw std::runtime_error("Bingham normalizer: quadrature gave F = " + detail::format_number(F));
  return std::log(F);
}

// The nodes in SIMD registers, structure of arrays: lane j of block b is node b * W + j; the lanes
// past the 14th repeat the last node with weight 0 (they add exact zeros: every value is finite).
using Batch = xsimd::batch<double>;
constexpr std::size_t kLanes = Batch::size;
constexpr std::size_t kBlocks = (kHalfNodes + kLanes - 1) / kLanes;

struct ContourBlocks {
  alignas(64) double s_re[kBlocks * kLanes], s_im[kBlocks * kLanes];
  alignas(64) double w_re[kBlocks * kLanes], w_im[kBlocks * kLanes];
  ContourBlocks() {
    const TalbotContour& c = contour();
    for (std::size_t k = 0; k < kBlocks * kLanes; ++k) {
      const std::size_t node = k < kHalfNodes ? k : kHalfNodes - 1;
      s_re[k] = c.s[node].real();
      s_im[k] = c.s[node].imag();
      w_re[k] = k < kHalfNodes ? c.weight[node].real() : 0.0;
      w_im[k] = k < kHalfNodes ? c.weight[node].imag() : 0.0;
    }
  }
};

const ContourBlocks& blocks() {
  static const ContourBlocks b;
  return b;
}

// Complex numbers as (re, im) register pairs. std::complex's division and sqrt would take libgcc's
// fully IEEE-careful paths (__divdc3, csqrt), scalar and with scaling and special cases that are not
// needed here: every value is finite and far from overflow (|s + lambda| < 1e160).
struct CBatch {
  Batch re, im;
};
inline CBatch mul(const CBatch& a, const CBatch& b) {
  return {a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re};
}
inline CBatch inverse(const CBatch& a) {
  const Batch d = 1.0 / (a.re * a.re + a.im * a.im);
  return {a.re * d, -(a.im * d)};
}
// sqrt of the product of two factors whose arguments lie in (0, pi), on the branch whose argument
// is half the sum, i.e. with a non-negative imaginary part; cancellation-free in both half-planes:
// with w = x + i y, r = |w|, t = sqrt((r + |x|) / 2): for x >= 0 the root is (t, y / 2t), negated
// if that has a negative imaginary part; for x < 0 it is (y / 2t, t). Selects, not branches.
inline CBatch pair_sqrt(const CBatch& a, const CBatch& b) {
  const CBatch w = mul(a, b);
  const Batch r = xsimd::sqrt(w.re * w.re + w.im * w.im);
  const auto right = w.re >= 0.0;
  const Batch t = xsimd::sqrt(0.5 * (r + xsimd::abs(w.re)));
  const Batch other = 0.5 * w.im / t;
  const auto flip = other < 0.0;
  return {xsimd::select(right, xsimd::select(flip, -t, t), other),
          xsimd::select(right, xsimd::select(flip, -other, other), t)};
}

// One block's e^{s} s' (2/N) G(s), and the shifted nodes s + lambda_i.
struct BlockTerms {
  CBatch g;
  CBatch shifted[3];
};
inline BlockTerms block_terms(const ContourBlocks& c, std::size_t b, const double (&lambda)[3]) {
  BlockTerms out;
  const Batch s_re = Batch::load_aligned(c.s_re + b * kLanes), s_im = Batch::load_aligned(c.s_im + b * kLanes);
  for (int i = 0; i < 3; ++i) out.shifted[i] = {s_re + lambda[i], s_im};
  const CBatch weight{Batch::load_aligned(c.w_re + b * kLanes), Batch::load_aligned(c.w_im + b * kLanes)};
  out.g = mul(weight, inverse(mul(pair_sqrt(out.shifted[0], out.shifted[1]), pair_sqrt(out.shifted[2], {s_re, s_im}))));
  return out;
}

}  // namespace

double log_normalizer(const Eigen::Vector3d& kappa) {
  check_concentrations(kappa);
  const ContourBlocks& c = blocks();
  const double lambda[3] = {-kappa[0], -kappa[1], -kappa[2]};
  Batch f(0.0);
  for (std::size_t b = 0; b < kBlocks; ++b) f += block_terms(c, b, lambda).g.im;
  return log_of_positive(kTwoPiSquared * xsimd::hadd(f));
}

NormalizerDerivatives log_normalizer_derivatives(const Eigen::Vector3d& kappa, bool with_hessian) {
  check_concentrations(kappa);
  const ContourBlocks& c = blocks();
  const double lambda[3] = {-kappa[0], -kappa[1], -kappa[2]};

  // Accumulate F, dF/dz_i and (optionally) d2F/dz_i dz_j, all up to the common factor 2 pi^2; F
  // exactly as log_normalizer does (the same bits).
  Batch f(0.0), df[3] = {Batch(0.0), Batch(0.0), Batch(0.0)};
  Batch d2f[6] = {Batch(0.0), Batch(0.0), Batch(0.0), Batch(0.0), Batch(0.0), Batch(0.0)};  // 00 11 22 01 02 12
  for (std::size_t b = 0; b < kBlocks; ++b) {
    const BlockTerms t = block_terms(c, b, lambda);
    f += t.g.im;
    CBatch gi[3], inv[3];
    for (int i = 0; i < 3; ++i) {
      inv[i] = inverse(t.shifted[i]);
      gi[i] = mul(t.g, inv[i]);
      df[i] += 0.5 * gi[i].im;
    }
    if (with_hessian) {
      for (int i = 0; i < 3; ++i) d2f[i] += 0.75 * mul(gi[i], inv[i]).im;
      d2f[3] += 0.25 * mul(gi[0], inv[1]).im;
      d2f[4] += 0.25 * mul(gi[0], inv[2]).im;
      d2f[5] += 0.25 * mul(gi[1], inv[2]).im;
    }
  }

  NormalizerDerivatives out;
  const double F = xsimd::hadd(f);
  out.log_F = log_of_positive(kTwoPiSquared * F);
  for (int i = 0; i < 3; ++i) out.dlog_F[i] = xsimd::hadd(df[i]) / F;
  // The four moments sum to one; the fourth (the mode's, >= 1/4) loses nothing by the subtraction.
  out.dlog_F[3] = 1.0 - out.dlog_F[0] - out.dlog_F[1] - out.dlog_F[2];
  out.hess_log_F.setZero();
  if (with_hessian) {
    constexpr int row[6] = {0, 1, 2, 0, 0, 1}, col[6] = {0, 1, 2, 1, 2, 2};
    for (int e = 0; e < 6; ++e) {
      const int i = row[e], j = col[e];
      const double h = xsimd::hadd(d2f[e]) / F - out.dlog_F[i] * out.dlog_F[j];
      out.hess_log_F(i, j) = h;
      out.hess_log_F(j, i) = h;
    }
    // Rows of the Hessian sum to zero (the moments sum to one): this fills the z4 row and column
    // without the cancellation a direct E[x4^4] - m4^2 would suffer when m4 ~ 1.
    for (int i = 0; i < 3; ++i) {
      const double h = -(out.hess_log_F(i, 0) + out.hess_log_F(i, 1) + out.hess_log_F(i, 2));
      out.hess_log_F(i, 3) = h;
      out.hess_log_F(3, i) = h;
    }
    out.hess_log_F(3, 3) = -(out.hess_log_F(3, 0) + out.hess_log_F(3, 1) + out.hess_log_F(3, 2));
  }
  return out;
}

}  // namespace bmm::BMM_SIMD_NS
