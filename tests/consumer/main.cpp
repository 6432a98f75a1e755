// Builds against the installed package only; exits non-zero if the library misbehaves.
#include <bmm/engine/filters.hpp>
#include <bmm/kernels/normalizer.hpp>
#include <bmm/models/bingham.hpp>
#include <bmm/models/fit.hpp>
#include <bmm/models/map_estimate.hpp>
#include <bmm/models/measurement_models.hpp>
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

  // A control loop as README.md shows it: filters built once, measurement mixtures made in place.
  const bmm::Quaternion truth = bmm::Quaternion(0.8, 0.2, -0.4, 0.4).normalized();
  const bmm::GaussianMeasurementModel model;  // p_G, kappa -60, alpha (0.95, 0.05)
  bmm::SmcOptions so;
  so.particles = 20000;
  so.threads = 2;
  bmm::SmcFilter smc(so);
  bmm::MultiplyReduceFilter mr;  // N_max 10, Runnalls reduction, exact product weights
  bmm::BinghamMixture z;
  const bmm::QuaternionArray<double> noise = bmm::sample(bmm::gaussian_noise(-1200), 5, 11);
  for (std::size_t t = 0; t < noise.size(); ++t) {
    model.measurement_mixture((noise[t] * truth).normalized(), z);
    smc.step(z);
    mr.step(z);
  }
  bmm::MapEstimator map;
  const double smc_err = bmm::angular_distance_deg(map.estimate(smc.posterior(), 1).mode, truth);
  const double mr_err = bmm::angular_distance_deg(map.estimate(mr.posterior(), 1).mode, truth);

  std::printf("consumer: F(-120,-120,0) relative error %.2e; fit k1 %.2f (true %.0f); MAP error after 5 views: "
              "SMC %.2f deg, M+R %.2f deg\n",
              rel, f.kappa()[0], b.kappa()[0], smc_err, mr_err);
  return (rel < 1e-12 && k1_err < 0.1 && smc_err < 5 && mr_err < 5) ? 0 : 1;
}
