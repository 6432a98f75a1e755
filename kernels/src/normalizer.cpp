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
#include "bmm/kernels/normalizer.hpp"

#include "format_number.hpp"

#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <stdexcept>

namespace bmm {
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

// std::complex's division and sqrt take libgcc's fully IEEE-careful paths (__divdc3, csqrt), several
// times slower than needed: every value here is finite and far from overflow (|s + lambda| < 1e160).
inline cplx mul(cplx a, cplx b) {
  return {a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real()};
}
inline cplx inverse(cplx a) {
  const double d = 1.0 / (a.real() * a.real() + a.imag() * a.imag());
  return {a.real() * d, -a.imag() * d};
}
inline cplx div(cplx a, cplx b) { return mul(a, inverse(b)); }

// sqrt of the product of two factors whose arguments lie in (0, pi), on the branch whose argument
// is half the sum, i.e. with a non-negative imaginary part. Cancellation-free in both half-planes.
inline cplx pair_sqrt(cplx a, cplx b) {
  const cplx w = mul(a, b);
  const double x = w.real(), y = w.imag();
  const double r = std::sqrt(x * x + y * y);
  if (x >= 0) {
    const double re = std::sqrt(0.5 * (r + x));
    const double im = 0.5 * y / re;
    return im < 0 ? cplx(-re, -im) : cplx(re, im);
  }
  const double im = std::sqrt(0.5 * (r - x));  // the branch with Im >= 0
  return {0.5 * y / im, im};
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

}  // namespace

double log_normalizer(const Eigen::Vector3d& kappa) {
  check_concentrations(kappa);
  const TalbotContour& c = contour();
  const double l1 = -kappa[0], l2 = -kappa[1], l3 = -kappa[2];
  double sum = 0;
  for (int k = 0; k < kHalfNodes; ++k) {
    const cplx s = c.s[k];
    const cplx g = div(c.weight[k], mul(pair_sqrt(s + l1, s + l2), pair_sqrt(s + l3, s)));
    sum += g.imag();
  }
  return log_of_positive(kTwoPiSquared * sum);
}

NormalizerDerivatives log_normalizer_derivatives(const Eigen::Vector3d& kappa, bool with_hessian) {
  check_concentrations(kappa);
  const TalbotContour& c = contour();
  const std::array<double, 4> lambda{-kappa[0], -kappa[1], -kappa[2], 0.0};

  // Accumulate F, dF/dz_i and (optionally) d2F/dz_i dz_j, all up to the common factor 2 pi^2.
  double f = 0;
  std::array<double, 3> df{};
  Eigen::Matrix3d d2f = Eigen::Matrix3d::Zero();
  for (int k = 0; k < kHalfNodes; ++k) {
    const cplx s = c.s[k];
    std::array<cplx, 4> shifted;
    for (int i = 0; i < 4; ++i) shifted[i] = s + lambda[i];
    const cplx g = div(c.weight[k], mul(pair_sqrt(shifted[0], shifted[1]), pair_sqrt(shifted[2], shifted[3])));
    f += g.imag();
    std::array<cplx, 3> inv;
    for (int i = 0; i < 3; ++i) {
      inv[i] = inverse(shifted[i]);
      df[i] += 0.5 * mul(g, inv[i]).imag();
    }
    if (with_hessian) {
      for (int i = 0; i < 3; ++i) {
        d2f(i, i) += 0.75 * mul(g, mul(inv[i], inv[i])).imag();
        for (int j = i + 1; j < 3; ++j) d2f(i, j) += 0.25 * mul(g, mul(inv[i], inv[j])).imag();
      }
    }
  }

  NormalizerDerivatives out;
  out.log_F = log_of_positive(kTwoPiSquared * f);
  for (int i = 0; i < 3; ++i) out.dlog_F[i] = df[i] / f;
  // The four moments sum to one; the fourth (the mode's, >= 1/4) loses nothing by the subtraction.
  out.dlog_F[3] = 1.0 - out.dlog_F[0] - out.dlog_F[1] - out.dlog_F[2];
  out.hess_log_F.setZero();
  if (with_hessian) {
    for (int i = 0; i < 3; ++i) {
      for (int j = i; j < 3; ++j) {
        const double h = d2f(i, j) / f - out.dlog_F[i] * out.dlog_F[j];
        out.hess_log_F(i, j) = h;
        out.hess_log_F(j, i) = h;
      }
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

}  // namespace bmm
