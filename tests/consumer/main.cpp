// Builds against the installed package only; exits non-zero if the library misbehaves.
#include <bmm/kernels/normalizer.hpp>
#include <bmm/models/bingham.hpp>
#include <bmm/models/fit.hpp>
#include <bmm/models/sampling.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>

int main() {
  const double two_pi2 = 2 * std::numbers::pi * std::numbers::pi;
  const double a = 120;
  // F(-a, -a, 0) = 2 pi^2 (1 - e^-a) / a.
  const double F = std::exp(bmm::log_normalizer({-a, -a, 0}));
  const double expected = two_pi2 * -std::expm1(-a) / a;
  const double rel = std::abs(F / expected - 1);

  const bmm::Bingham b({-200, -50, -10}, Eigen::Matrix4d::Identity());
  const bmm::QuaternionArray<double> s = bmm::sample(b, 20000, 7);
  const bmm::Bingham f = bmm::fit_bingham(s.view());
  const double k1_err = std::abs(f.kappa()[0] / b.kappa()[0] - 1);

  std::printf("consumer: F(-120,-120,0) relative error %.2e; fit k1 %.2f (true %.0f)\n", rel, f.kappa()[0], b.kappa()[0]);
  return (rel < 1e-12 && k1_err < 0.1) ? 0 : 1;
}
