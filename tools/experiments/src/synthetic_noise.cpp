// The noise laws of the rotation measurements (synthetic.hpp, III-A): the Maxwell (chi_3) distribution
// of the error angle and the calibration of sigma to a quantile, for the gaussian and the heavy law.
#include "bmm/experiments/synthetic.hpp"

#include "format_number.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace bmm {
namespace {

using detail::format_number;

constexpr double kPi = std::numbers::pi;

}  // namespace

double maxwell_cdf(double x) {
  if (!(x > 0)) return 0;
  return std::erf(x / std::numbers::sqrt2) - std::sqrt(2 / kPi) * x * std::exp(-x * x / 2);
}

double maxwell_quantile(double p) {
  if (!(p > 0 && p < 1)) throw std::invalid_argument("maxwell_quantile: p = " + format_number(p) + " must be in (0, 1)");
  // The chi_3 CDF is increasing; bisect on [0, 40] (F(40) = 1 to double precision) to the last bit.
  double lo = 0, hi = 40;
  for (int i = 0; i < 200 && hi - lo > 0; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (maxwell_cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double heavy_noise_sigma(double angle, double p, double fraction, double scale) {
  const std::string who = "heavy_noise_sigma: ";
  if (!(std::isfinite(angle) && angle > 0)) throw std::invalid_argument(who + "angle = " + format_number(angle) + " must be finite and > 0");
  if (!(p > 0 && p < 1)) throw std::invalid_argument(who + "p = " + format_number(p) + " must be in (0, 1)");
  if (!(fraction >= 0 && fraction < 1))
    throw std::invalid_argument(who + "fraction = " + format_number(fraction) + " must be in [0, 1)");
  if (!(std::isfinite(scale) && scale >= 1)) throw std::invalid_argument(who + "scale = " + format_number(scale) + " must be finite and >= 1");
  // G(sigma) = P(|omega| <= angle) decreases in sigma. Bracket: sigma_hi = angle / chi3^-1(p) gives
  // G <= p (the outlier term's M(angle / (s sigma)) <= M(angle / sigma) = p); sigma_lo = sigma_hi / s
  // gives G >= p (M(angle / sigma_lo) >= M(angle / (s sigma_lo)) = p).
  const double hi0 = angle / maxwell_quantile(p);
  double lo = hi0 / scale, hi = hi0;
  const auto G = [&](double sigma) { return (1 - fraction) * maxwell_cdf(angle / sigma) + fraction * maxwell_cdf(angle / (scale * sigma)); };
  for (int i = 0; i < 200 && hi - lo > 0; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (G(mid) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double tangent_noise_sigma(double angle, double p) {
  if (!(std::isfinite(angle) && angle > 0))
    throw std::invalid_argument("tangent_noise_sigma: angle = " + format_number(angle) + " must be finite and > 0");
  return angle / maxwell_quantile(p);
}

}  // namespace bmm
