// Bingham sampling (models/src/sampling_simd.cpp) and the PCG streams behind it (kernels/random.hpp).
//
// The references are independent of the samplers: pcg-cpp's pcg32 streams and the documented
// transforms (at K = 0 every exact candidate is accepted, so the output is rebuilt from them),
// analytic moments dlogF/dk_i from the normalizer,
// a numerically integrated CDF of c_a^2 + c_b^2 (the 1-D form of F, bingham-math.md), the
// analytic acceptance rate of the Kent-Ganeiber-Mardia envelope, and the known laws of U(0,1)
// and N(0,1). Every generator is seeded; every statistical check states its critical value.
#include "bmm/kernels/normalizer.hpp"
#include "bmm/kernels/random.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/sampling.hpp"

#include <doctest/doctest.h>

#include <Eigen/QR>
#include <oneapi/tbb/task_arena.h>
#include <pcg_random.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdlib>
#include <new>
#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

// Every allocation of this test program is counted (g_allocations), to check paths that allocate nothing.
#include "counting_allocator.hpp"

namespace {

using bmm::Bingham;
using bmm::SamplingMethod;
using bmm::SamplingOptions;

// 5 sigma: a two-sided normal tail of 5.7e-7 per comparison, so the ~100 mean comparisons below
// have a family-wise false-alarm probability below 1e-4 while a biased sampler still fails.
constexpr double kSigmas = 5.0;
// Kolmogorov-Smirnov: P(sqrt(n) D_n > 2.5) ~ 2 exp(-2 * 2.5^2) = 7.5e-6 (asymptotic law).
constexpr double kKsCritical = 2.5;

/// A fixed, non-axis-aligned orthonormal basis (Q of a QR decomposition of a fixed matrix).
Eigen::Matrix4d fixed_basis() {
  Eigen::Matrix4d M;
  M << 0.3, -1.2, 0.5, 2.0,  //
      1.1, 0.4, -0.7, 0.2,   //
      -0.6, 0.9, 1.3, -0.4,  //
      0.8, 0.1, 0.2, 1.5;
  return Eigen::HouseholderQR<Eigen::Matrix4d>(M).householderQ();
}

Bingham make_bingham(double k1, double k2, double k3) {
  return Bingham(Eigen::Vector3d(k1, k2, k3), fixed_basis());
}

std::string label(const Bingham& b, SamplingMethod method) {
  const auto& k = b.kappa();
  return std::string(method == SamplingMethod::exact ? "exact" : "MH") + " K=(" +
         std::to_string(k[0]) + ", " + std::to_string(k[1]) + ", " + std::to_string(k[2]) + ")";
}

/// c_i = v_i . x, the sample's coordinates in the Bingham's eigenbasis.
Eigen::Vector4d eigen_coordinates(const Bingham& b, const bmm::Quaternion& q) {
  return b.basis().transpose() * q.wxyz();
}

/// Mean and its standard error by batch means (batches of `batch` consecutive values): valid for
/// i.i.d. draws and for MH chains whose autocorrelation time is much shorter than a batch.
struct MeanWithError {
  double mean = 0, standard_error = 0;
};
MeanWithError batch_mean(const std::vector<double>& v, std::size_t batch) {
  const std::size_t n_batches = v.size() / batch;
  std::vector<double> means(n_batches, 0.0);
  for (std::size_t j = 0; j < n_batches; ++j) {
    for (std::size_t i = 0; i < batch; ++i) means[j] += v[j * batch + i];
    means[j] /= static_cast<double>(batch);
  }
  double mean = 0;
  for (double m : means) mean += m;
  mean /= static_cast<double>(n_batches);
  double var = 0;
  for (double m : means) var += (m - mean) * (m - mean);
  var /= static_cast<double>(n_batches - 1);
  return {mean, std::sqrt(var / static_cast<double>(n_batches))};
}

/// log I0(x), x >= 0: the library's std::cyl_bessel_i below 500, above it the asymptotic series
/// I0(x) ~ e^x / sqrt(2 pi x) (1 + 1/(8x) + 9/(2 (8x)^2) + 225/(6 (8x)^3) + 11025/(24 (8x)^4)),
/// whose next term is below 1e-13 there.
double log_bessel_i0(double x) {
  if (x < 500.0) return std::log(std::cyl_bessel_i(0.0, x));
  const double r = 1.0 / (8.0 * x);
  const double series = 1.0 + r * (1.0 + r * (9.0 / 2.0 + r * (225.0 / 6.0 + r * 11025.0 / 24.0)));
  return x - 0.5 * std::log(2.0 * std::numbers::pi * x) + std::log(series);
}

/// CDF of u = c_a^2 + c_b^2 under B(K) in the eigenbasis (z = (k1, k2, k3, 0)): with c = (cos t cos
/// alpha, cos t sin alpha, sin t cos beta, sin t sin beta) over the pairs (a, b), (c, d) and u = cos^2 t,
/// the angles integrate out analytically and the density of u on [0, 1] is proportional to
///   exp((z_a + z_b) u / 2 + (z_c + z_d)(1 - u) / 2) I0((z_a - z_b) u / 2) I0((z_c - z_d)(1 - u) / 2).
/// Integrated by Simpson's rule in s with u = sin^2(pi s / 2), which crowds nodes at both ends
/// where peaked densities live; linear interpolation in s between Simpson nodes.
class PairMarginalCdf {
 public:
  PairMarginalCdf(const Eigen::Vector3d& kappa, int a, int b) {
    const std::array<double, 4> z = {kappa[0], kappa[1], kappa[2], 0.0};
    std::array<int, 2> rest{};
    int r = 0;
    for (int i = 0; i < 4; ++i)
      if (i != a && i != b) rest[r++] = i;
    const double za = z[a], zb = z[b], zc = z[rest[0]], zd = z[rest[1]];
    const int n = 2 * kIntervals;
    std::vector<double> log_f(n + 1);
    double max_log = -INFINITY;
    for (int j = 0; j <= n; ++j) {
      const double s = static_cast<double>(j) / n;
      const double sn = std::sin(0.5 * std::numbers::pi * s), cs = std::cos(0.5 * std::numbers::pi * s);
      const double u = sn * sn, one_minus_u = cs * cs;
      const double du_ds = 0.5 * std::numbers::pi * std::sin(std::numbers::pi * s);
      log_f[j] = du_ds <= 0.0 ? -INFINITY
                              : 0.5 * (za + zb) * u + 0.5 * (zc + zd) * one_minus_u +
                                    log_bessel_i0(0.5 * std::abs(za - zb) * u) +
                                    log_bessel_i0(0.5 * std::abs(zc - zd) * one_minus_u) +
                                    std::log(du_ds);
      max_log = std::max(max_log, log_f[j]);
    }
    cdf_.assign(kIntervals + 1, 0.0);
    const double h = 1.0 / n;
    for (int k = 0; k < kIntervals; ++k) {
      const double f0 = std::exp(log_f[2 * k] - max_log), f1 = std::exp(log_f[2 * k + 1] - max_log),
                   f2 = std::exp(log_f[2 * k + 2] - max_log);
      cdf_[k + 1] = cdf_[k] + h / 3.0 * (f0 + 4.0 * f1 + f2);
    }
    const double total = cdf_.back();
    for (double& c : cdf_) c /= total;
  }

  double operator()(double u) const {
    u = std::clamp(u, 0.0, 1.0);
    const double s = 2.0 / std::numbers::pi * std::asin(std::sqrt(u));
    const double pos = s * kIntervals;
    const int k = std::min(static_cast<int>(pos), kIntervals - 1);
    const double frac = pos - k;
    return cdf_[k] + frac * (cdf_[k + 1] - cdf_[k]);
  }

 private:
  static constexpr int kIntervals = 100000;
  std::vector<double> cdf_;  // at s = k / kIntervals
};

/// sqrt(n) times the Kolmogorov-Smirnov distance between the sample and a CDF.
template <class Cdf>
double ks_statistic(std::vector<double> values, const Cdf& cdf) {
  std::sort(values.begin(), values.end());
  const double n = static_cast<double>(values.size());
  double d = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double f = cdf(values[i]);
    d = std::max({d, f - static_cast<double>(i) / n, static_cast<double>(i + 1) / n - f});
  }
  return std::sqrt(n) * d;
}

/// The KGM envelope parameter by plain bisection (independent of the sampler's Newton solve).
double kgm_b(const Eigen::Vector3d& kappa) {
  const auto h = [&](double b) {
    double s = 1.0 / b - 1.0;  // lambda_4 = 0
    for (int i = 0; i < 3; ++i) s += 1.0 / (b - 2.0 * kappa[i]);
    return s;
  };
  double lo = 1.0, hi = 4.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (h(mid) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

/// Expected acceptance of the KGM sampler: accepted mass over envelope mass,
///   P = Int f* / (M* Int g*) = F(K) sqrt(det Omega) (b/4)^2 e^{(4-b)/2} / (2 pi^2),
/// with Int (x^T Omega x)^-2 dS = 2 pi^2 / sqrt(det Omega), Omega = I + 2 Lambda / b.
double kgm_expected_acceptance(const Eigen::Vector3d& kappa) {
  const double b = kgm_b(kappa);
  double log_p = bmm::log_normalizer(kappa) + 2.0 * std::log(b / 4.0) + 0.5 * (4.0 - b) -
                 std::log(2.0 * std::numbers::pi * std::numbers::pi);
  for (int i = 0; i < 3; ++i) log_p += 0.5 * std::log(1.0 - 2.0 * kappa[i] / b);
  return std::exp(log_p);
}

const std::vector<Eigen::Vector3d>& moment_cases() {
  static const std::vector<Eigen::Vector3d> cases = {
      {0, 0, 0}, {-1, -1, -1}, {-10, -2, -1}, {-900, -480, -27}, {-5000, -100, 0}};
  return cases;
}

bool bit_identical(const bmm::QuaternionArray<double>& a, const bmm::QuaternionArray<double>& b) {
  if (a.size() != b.size()) return false;
  const std::size_t bytes = a.size() * sizeof(double);
  return std::memcmp(a.w().data(), b.w().data(), bytes) == 0 &&
         std::memcmp(a.x().data(), b.x().data(), bytes) == 0 &&
         std::memcmp(a.y().data(), b.y().data(), bytes) == 0 &&
         std::memcmp(a.z().data(), b.z().data(), bytes) == 0;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Random streams

TEST_CASE("uniform stream lies in (0 1) with mean 1/2 and variance 1/12 and is deterministic per seed and stream") {
  const std::size_t n = 1 << 20;
  std::vector<double> u(n);
  bmm::fill_uniform(42, 7, u);
  double mean = 0, var = 0;
  std::size_t outside = 0;
  for (double v : u) {
    outside += !(v > 0.0 && v < 1.0);
    mean += v;
  }
  CHECK(outside == 0);
  mean /= n;
  for (double v : u) var += (v - mean) * (v - mean);
  var /= n - 1;
  // SE of the mean sqrt(1/12 / n); of the variance sqrt((1/80 - 1/144) / n) (mu4 = 1/80).
  CHECK(std::abs(mean - 0.5) < kSigmas * std::sqrt(1.0 / 12.0 / n));
  CHECK(std::abs(var - 1.0 / 12.0) < kSigmas * std::sqrt((1.0 / 80.0 - 1.0 / 144.0) / n));
  CHECK(ks_statistic(u, [](double x) { return x; }) < kKsCritical);

  std::vector<double> again(n), other_stream(n), other_seed(n);
  bmm::fill_uniform(42, 7, again);
  bmm::fill_uniform(42, 8, other_stream);
  bmm::fill_uniform(43, 7, other_seed);
  CHECK(u == again);
  CHECK(u != other_stream);
  CHECK(u != other_seed);
  // 53 random bits: every value is a multiple of 2^-53, and the low bit is used.
  std::size_t off_grid = 0, odd = 0;
  for (double v : u) {
    const double k = v * 0x1p53;
    off_grid += k != std::floor(k);
    odd += std::fmod(k, 2.0) == 1.0;
  }
  CHECK(off_grid == 0);
  // Half of the values have the lowest bit set: 5 sigma of Binomial(n, 1/2).
  CHECK(std::abs(static_cast<double>(odd) - 0.5 * n) < kSigmas * 0.5 * std::sqrt(double(n)));
}

TEST_CASE("normal stream has N(0 1) moments and passes Kolmogorov-Smirnov against Phi") {
  const std::size_t n = 1 << 20;
  std::vector<double> z(n);
  bmm::fill_standard_normal(2024, 3, z);
  double m1 = 0, m2 = 0, m4 = 0;
  for (double v : z) {
    m1 += v;
    m2 += v * v;
    m4 += v * v * v * v;
  }
  m1 /= n;
  m2 /= n;
  m4 /= n;
  // Var z = 1, Var z^2 = 2, Var z^4 = 105 - 9 = 96.
  CHECK(std::abs(m1) < kSigmas * std::sqrt(1.0 / n));
  CHECK(std::abs(m2 - 1.0) < kSigmas * std::sqrt(2.0 / n));
  CHECK(std::abs(m4 - 3.0) < kSigmas * std::sqrt(96.0 / n));
  CHECK(ks_statistic(z, [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }) <
        kKsCritical);
  std::vector<double> again(n);
  bmm::fill_standard_normal(2024, 3, again);
  CHECK(z == again);
}

// ---------------------------------------------------------------------------------------------
// Bingham samplers

TEST_CASE("sample moments E (v_i . x)^2 match dlogF/dk_i for both samplers") {
  const std::size_t n = 200000;
  for (const auto& k : moment_cases()) {
    const Bingham b = make_bingham(k[0], k[1], k[2]);
    for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
      SamplingOptions options;
      options.method = method;
      options.block_size = 5000;  // batches of 1000 below never straddle two MH chains
      const auto samples = bmm::sample(b, n, 1234567, options);
      std::array<std::vector<double>, 4> squared;
      for (auto& s : squared) s.resize(n);
      for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector4d c = eigen_coordinates(b, samples[j]);
        for (int i = 0; i < 4; ++i) squared[i][j] = c[i] * c[i];
      }
      for (int i = 0; i < 4; ++i) {
        const MeanWithError e = batch_mean(squared[i], 1000);
        INFO(label(b, method), " i=", i + 1, " sample ", e.mean, " +- ", e.standard_error,
             " analytic ", b.moments()[i]);
        CHECK(std::abs(e.mean - b.moments()[i]) < kSigmas * e.standard_error);
        // The error bar itself must be that of a sane sample (not inflated by a stuck chain):
        // below 2% of the moment for these n.
        CHECK(e.standard_error < 0.02 * b.moments()[i]);
      }
    }
  }
}

TEST_CASE("MH with thinning and no burn-in keeps the moments and counts proposals exactly") {
  const Bingham b = make_bingham(-60, -20, -5);
  SamplingOptions options;
  options.method = SamplingMethod::metropolis_hastings;
  options.burn_in = 0;
  options.thinning = 3;
  options.block_size = 2000;
  const std::size_t n = 100000;
  bmm::QuaternionArray<double> samples(n);
  const bmm::SamplingSummary summary = bmm::sample(b, 99, samples.mutable_view(), options);
  CHECK(summary.blocks == 50);
  CHECK(summary.proposals == n * 3);
  CHECK(summary.accepted <= summary.proposals);
  for (int i = 0; i < 4; ++i) {
    std::vector<double> sq(n);
    for (std::size_t j = 0; j < n; ++j) sq[j] = std::pow(eigen_coordinates(b, samples[j])[i], 2);
    const MeanWithError e = batch_mean(sq, 1000);
    INFO("i=", i + 1, " sample ", e.mean, " +- ", e.standard_error, " analytic ", b.moments()[i]);
    CHECK(std::abs(e.mean - b.moments()[i]) < kSigmas * e.standard_error);
  }
  // Each of the 50 blocks runs kSamplingLanes chains, each with its own burn-in.
  options.burn_in = 25;
  options.thinning = 1;
  CHECK(bmm::sample(b, 7, samples.mutable_view(), options).proposals == 50 * bmm::kSamplingLanes * 25 + n);
  // A block with fewer samples than lanes runs (and counts) only as many chains as samples.
  bmm::QuaternionArray<double> few(3);
  options.block_size = 100;
  CHECK(bmm::sample(b, 7, few.mutable_view(), options).proposals == 3 * 25 + 3);
}

TEST_CASE("the numeric pair-marginal CDF reproduces closed forms") {
  // Uniform: c1^2 + c2^2 ~ U(0, 1) on S^3.
  const PairMarginalCdf uniform(Eigen::Vector3d(0, 0, 0), 0, 1);
  // K = (-a, -a, 0): density of u = c1^2 + c2^2 is prop. to e^{-a u}.
  const double a = 300;
  const PairMarginalCdf exponential(Eigen::Vector3d(-a, -a, 0), 0, 1);
  for (double u : {1e-5, 1e-4, 1e-3, 0.003, 0.01, 0.1, 0.5, 0.9, 0.99999}) {
    CHECK(uniform(u) == doctest::Approx(u).epsilon(1e-9));
    CHECK(exponential(u) == doctest::Approx(-std::expm1(-a * u) / -std::expm1(-a)).epsilon(1e-7));
  }
}

TEST_CASE("Kolmogorov-Smirnov test of c_a^2 + c_b^2 against the numerically integrated law") {
  struct Case {
    Eigen::Vector3d kappa;
    int a, b;
  };
  const std::vector<Case> cases = {{{0, 0, 0}, 0, 3},          {{-1, -1, -1}, 0, 3},
                                   {{-10, -2, -1}, 0, 3},      {{-10, -2, -1}, 0, 1},
                                   {{-900, -480, -27}, 2, 3},  {{-900, -480, -27}, 0, 2},
                                   {{-5000, -100, 0}, 1, 3},   {{-5000, -100, 0}, 0, 1}};
  const std::size_t n = 100000;
  for (const Case& c : cases) {
    const Bingham b = make_bingham(c.kappa[0], c.kappa[1], c.kappa[2]);
    const PairMarginalCdf cdf(b.kappa(), c.a, c.b);
    for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
      SamplingOptions options;
      options.method = method;
      // KS assumes independent draws: thin the MH chain so consecutive kept states are nearly so
      // (a kept state repeats the previous one only if 10 proposals in a row were rejected).
      options.thinning = method == SamplingMethod::exact ? 1 : 10;
      const auto samples = bmm::sample(b, n, 777, options);
      std::vector<double> u(n);
      for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector4d x = eigen_coordinates(b, samples[j]);
        u[j] = x[c.a] * x[c.a] + x[c.b] * x[c.b];
      }
      const double ks = ks_statistic(u, cdf);
      INFO(label(b, method), " pair (", c.a + 1, ",", c.b + 1, ") sqrt(n) D = ", ks);
      CHECK(ks < kKsCritical);
    }
  }
}

TEST_CASE("two-sample Kolmogorov-Smirnov of (v4 . x)^2 between the MH and exact samplers") {
  const std::size_t n = 100000;
  for (const auto& k : moment_cases()) {
    const Bingham b = make_bingham(k[0], k[1], k[2]);
    std::array<std::vector<double>, 2> mode_projection;
    for (int m = 0; m < 2; ++m) {
      SamplingOptions options;
      options.method = m == 0 ? SamplingMethod::exact : SamplingMethod::metropolis_hastings;
      options.thinning = m == 0 ? 1 : 10;  // near-independent MH draws, as above
      const auto samples = bmm::sample(b, n, 4242 + m, options);
      mode_projection[m].resize(n);
      for (std::size_t j = 0; j < n; ++j) mode_projection[m][j] = std::pow(eigen_coordinates(b, samples[j])[3], 2);
      std::sort(mode_projection[m].begin(), mode_projection[m].end());
    }
    // D = sup |F_exact - F_MH| over the merged sample; sqrt(n m / (n + m)) D has the same
    // asymptotic Kolmogorov law as the one-sample statistic, so the same critical value applies.
    const auto& a = mode_projection[0];
    const auto& c = mode_projection[1];
    std::size_t i = 0, j = 0;
    double d = 0;
    while (i < n && j < n) {
      const double v = std::min(a[i], c[j]);
      while (i < n && a[i] == v) ++i;
      while (j < n && c[j] == v) ++j;
      d = std::max(d, std::abs(static_cast<double>(i) - static_cast<double>(j)) / n);
    }
    const double statistic = std::sqrt(0.5 * n) * d;
    INFO("K=(", k[0], ", ", k[1], ", ", k[2], ") sqrt(n/2) D = ", statistic);
    CHECK(statistic < kKsCritical);
  }
}

TEST_CASE("exact sampler acceptance rate matches the analytic envelope efficiency") {
  struct Case {
    Eigen::Vector3d kappa;
    double quoted;  // the approximate values of bingham-math.md ("~0.98"), checked to +-0.01
  };
  const std::vector<Case> cases = {{{0, 0, 0}, 1.0},
                                   {{-1, -1, -1}, 0.98},
                                   {{-10, -2, -1}, 0.84},
                                   {{-900, -480, -27}, 0.45},
                                   {{-5000, -100, 0}, std::nan("")},
                                   {{-1e5, -1e5, -1e5}, 0.447}};
  const std::size_t n = 200000;
  for (const Case& c : cases) {
    const Bingham b = make_bingham(c.kappa[0], c.kappa[1], c.kappa[2]);
    const double expected = kgm_expected_acceptance(b.kappa());
    bmm::QuaternionArray<double> samples(n);
    const bmm::SamplingSummary summary = bmm::sample(b, 31337, samples.mutable_view());
    CHECK(summary.accepted == n);
    const double rate = summary.acceptance_rate();
    // Binomial: accepted / proposals with p = expected; SE sqrt(p (1 - p) / proposals).
    const double se = std::sqrt(expected * (1 - expected) / static_cast<double>(summary.proposals));
    INFO("K=(", c.kappa[0], ", ", c.kappa[1], ", ", c.kappa[2], ") rate ", rate, " expected ", expected);
    CHECK(expected <= 1.0 + 1e-12);
    CHECK(std::abs(rate - expected) <= kSigmas * se + 1e-15);
    if (!std::isnan(c.quoted)) CHECK(std::abs(expected - c.quoted) < 0.01);
  }
  // At K = 0 the envelope is the target: every candidate is accepted.
  bmm::QuaternionArray<double> samples(1000);
  CHECK(bmm::sample(Bingham(), 5, samples.mutable_view()).proposals == 1000);
}

TEST_CASE("same seed gives bit-identical samples on 1 and 2 threads and other seeds differ") {
  const Bingham b = make_bingham(-900, -480, -27);
  for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
    SamplingOptions options;
    options.method = method;
    options.block_size = 1000;
    const std::size_t n = 20500;  // 21 blocks, the last one partial
    bmm::QuaternionArray<double> one, two, two_again, other_seed;
    bmm::SamplingSummary summary_one, summary_two;
    tbb::task_arena arena1(1), arena2(2);
    arena1.execute([&] {
      one = bmm::QuaternionArray<double>(n);
      summary_one = bmm::sample(b, 2718, one.mutable_view(), options);
    });
    arena2.execute([&] {
      two = bmm::sample(b, n, 2718, options);
      two_again = bmm::QuaternionArray<double>(n);
      summary_two = bmm::sample(b, 2718, two_again.mutable_view(), options);
      other_seed = bmm::sample(b, n, 2719, options);
    });
    INFO(label(b, method));
    CHECK(bit_identical(one, two));
    CHECK(bit_identical(one, two_again));
    CHECK(summary_one.proposals == summary_two.proposals);
    CHECK(summary_one.accepted == summary_two.accepted);
    std::size_t equal = 0;
    for (std::size_t i = 0; i < n; ++i) equal += one[i] == other_seed[i];
    CHECK(equal < n / 100);  // MH chains may share a few starting states, never the stream
    // A prefix of the same blocks is the same: output depends on (seed, block), not on n.
    const auto prefix = bmm::sample(b, 3000, 2718, options);
    std::size_t prefix_mismatches = 0;
    for (std::size_t i = 0; i < 3000; ++i) prefix_mismatches += !(prefix[i] == one[i]);
    CHECK(prefix_mismatches == 0);
  }
}

TEST_CASE("first_stream selects the PCG streams: offsets reproduce later blocks, disjoint ranges differ") {
  const bmm::Bingham b({-40, -10, -2}, Eigen::Matrix4d::Identity());
  for (const auto method : {bmm::SamplingMethod::exact, bmm::SamplingMethod::metropolis_hastings}) {
    bmm::SamplingOptions o;
    o.method = method;
    o.block_size = 100;
    const bmm::QuaternionArray<double> all = bmm::sample(b, 300, 5, o);
    o.first_stream = 1;
    const bmm::QuaternionArray<double> later = bmm::sample(b, 200, 5, o);
    for (std::size_t i = 0; i < 200; ++i) CHECK(later[i] == all[100 + i]);
    o.first_stream = std::uint64_t{1} << 32;
    const bmm::QuaternionArray<double> other = bmm::sample(b, 300, 5, o);
    std::size_t equal = 0;
    for (std::size_t i = 0; i < 300; ++i) equal += other[i] == all[i];
    CHECK(equal == 0);
  }
}

TEST_CASE("every sample is a unit quaternion") {
  for (const auto& k : moment_cases()) {
    const Bingham b = make_bingham(k[0], k[1], k[2]);
    for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
      SamplingOptions options;
      options.method = method;
      const auto samples = bmm::sample(b, 20000, 11, options);
      double worst = 0;
      for (std::size_t i = 0; i < samples.size(); ++i)
        worst = std::max(worst, std::abs(samples[i].norm() - 1.0));
      INFO(label(b, method), " max | |q| - 1 | = ", worst);
      CHECK(worst < 1e-14);
    }
  }
}

TEST_CASE("invalid options and mismatched spans throw std::invalid_argument naming the field") {
  const Bingham b = make_bingham(-10, -2, -1);
  const auto throws_with = [&](const SamplingOptions& o, const std::string& field) {
    CHECK_FALSE(o.IsValid());
    CHECK(o.validate().find(field) != std::string::npos);
    try {
      bmm::sample(b, 10, 1, o);
      FAIL("no exception for ", field);
    } catch (const std::invalid_argument& e) {
      CHECK(std::string(e.what()).find(field) != std::string::npos);
    }
  };
  SamplingOptions o;
  CHECK(o.IsValid());
  o.burn_in = -1;
  throws_with(o, "burn_in");
  o = {};
  o.thinning = 0;
  throws_with(o, "thinning");
  o = {};
  o.block_size = 0;
  throws_with(o, "block_size");
  o = {};
  o.method = static_cast<SamplingMethod>(7);
  throws_with(o, "method");

  std::vector<double> w(10), x(10), y(9), z(10);
  const bmm::MutableQuaternionSpan<double> bad{w, x, y, z};
  CHECK_THROWS_AS(bmm::sample(b, 1, bad), std::invalid_argument);
  // Zero samples is valid and does nothing.
  CHECK(bmm::sample(b, 0, 1).size() == 0);
}

namespace {

/// The scalar reference of the documented uniform: U = (2k + 1) 2^-53, k = (a << 20) | (b >> 12)
/// from two consecutive pcg32 outputs a, b.
double reference_uniform(pcg32& g) {
  const std::uint64_t a = g(), b = g();
  return static_cast<double>(2 * ((a << 20) | (b >> 12)) + 1) * 0x1p-53;
}

/// The exact sampler's output at K = 0 rebuilt from the documented stream mapping alone: the
/// envelope is the target (b = 4, t = 0, acceptance probability 1 > U), so sample i of block b is
/// lane i mod L's (i / L)-th candidate, V w with w = (sqrt(rho) cos t1, sqrt(rho) sin t1,
/// sqrt(1 - rho) cos t2, sqrt(1 - rho) sin t2) and rho, t1 / 2 pi, t2 / 2 pi, U its uniforms.
bmm::QuaternionArray<double> reference_uniform_samples(const Eigen::Matrix4d& V, std::size_t n, std::uint64_t seed,
                                                       const SamplingOptions& o) {
  constexpr std::size_t L = bmm::kSamplingLanes;
  bmm::QuaternionArray<double> out(n);
  for (std::size_t begin = 0, block = 0; begin < n; begin += o.block_size, ++block) {
    const std::size_t count = std::min(o.block_size, n - begin);
    std::vector<pcg32> lanes;
    for (std::size_t j = 0; j < L; ++j) lanes.emplace_back(seed, (o.first_stream + block) * L + j);
    for (std::size_t i = 0; i < count; ++i) {
      pcg32& g = lanes[i % L];
      const double rho = reference_uniform(g);
      const double t1 = 2 * std::numbers::pi * reference_uniform(g);
      const double t2 = 2 * std::numbers::pi * reference_uniform(g);
      reference_uniform(g);  // U
      const Eigen::Vector4d w(std::sqrt(rho) * std::cos(t1), std::sqrt(rho) * std::sin(t1),
                              std::sqrt(1 - rho) * std::cos(t2), std::sqrt(1 - rho) * std::sin(t2));
      const Eigen::Vector4d q = V * w;
      out.w()[begin + i] = q[0];
      out.x()[begin + i] = q[1];
      out.y()[begin + i] = q[2];
      out.z()[begin + i] = q[3];
    }
  }
  return out;
}

}  // namespace

TEST_CASE("exact sampler at K = 0 equals the pcg32 reference of the documented stream mapping") {
  // The library's own SIMD build (e.g. AVX-512 with -march=native) against pcg-cpp: the lanes,
  // the stream numbers (first_stream + b) L + j, the order of the uniforms, the lane-order
  // compaction and the tails (n not a multiple of the lane count or of block_size).
  const Bingham b(Eigen::Vector3d::Zero(), fixed_basis());
  struct Case {
    std::size_t n, block_size;
    std::uint64_t first_stream;
  };
  const std::vector<Case> cases = {{0, 4096, 0},   {1, 4096, 0},       {7, 4096, 0},
                                   {9, 5, 0},      {8, 8, 3},          {1000, 37, 12345},
                                   {20001, 4096, 0}, {333, 100, std::uint64_t{7} << 32},
                                   {64, 16, (std::uint64_t{1} << 60) - 4}};
  for (const Case& c : cases) {
    SamplingOptions o;
    o.block_size = c.block_size;
    o.first_stream = c.first_stream;
    bmm::QuaternionArray<double> got(c.n);
    const bmm::SamplingSummary summary = bmm::sample(b, 99, got.mutable_view(), o);
    const auto expected = reference_uniform_samples(b.basis(), c.n, 99, o);
    double worst = 0;
    for (std::size_t i = 0; i < c.n; ++i)
      worst = std::max(worst, (got[i].wxyz() - expected[i].wxyz()).cwiseAbs().maxCoeff());
    // xsimd's sincos and the FMA rotation against std::sin/std::cos: a few ulp of 1.
    INFO("n ", c.n, " block_size ", c.block_size, " first_stream ", c.first_stream, " max error ", worst);
    CHECK(worst < 1e-14);
    CHECK(summary.samples == c.n);
    CHECK(summary.blocks == (c.n + c.block_size - 1) / c.block_size);
    CHECK(summary.proposals == c.n);
    CHECK(summary.accepted == c.n);
  }
}

TEST_CASE("n = 0 and n = 1 work for both samplers, block numbers beyond 2^60 are rejected") {
  const Bingham b = make_bingham(-900, -480, -27);
  for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
    SamplingOptions o;
    o.method = method;
    bmm::QuaternionArray<double> none(0), one(1);
    const bmm::SamplingSummary s0 = bmm::sample(b, 3, none.mutable_view(), o);
    CHECK(s0.samples == 0);
    CHECK(s0.blocks == 0);
    CHECK(s0.proposals == 0);
    const bmm::SamplingSummary s1 = bmm::sample(b, 3, one.mutable_view(), o);
    CHECK(s1.samples == 1);
    CHECK(s1.blocks == 1);
    CHECK(std::abs(one[0].norm() - 1.0) < 1e-14);
    // The single sample is the first of a longer call's.
    const auto longer = bmm::sample(b, 10, 3, o);
    CHECK(longer[0] == one[0]);
    if (method == SamplingMethod::metropolis_hastings) CHECK(s1.proposals == 1 + 100);  // 1 chain
    else CHECK(s1.proposals >= 1);
  }
  SamplingOptions o;
  o.first_stream = bmm::kSamplingBlockLimit;
  CHECK(o.validate().find("first_stream") != std::string::npos);
  o.first_stream = bmm::kSamplingBlockLimit - 2;
  o.block_size = 10;
  CHECK_NOTHROW(bmm::sample(b, 20, 1, o));  // blocks 2^60 - 2 and 2^60 - 1
  CHECK_THROWS_WITH_AS(bmm::sample(b, 21, 1, o), doctest::Contains("2^60"), std::invalid_argument);
}

TEST_CASE("bmm::sample allocates nothing, on 1 and 2 threads") {
  const Bingham b = make_bingham(-900, -480, -27);
  bmm::QuaternionArray<double> out(50000);
  for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
    SamplingOptions o;
    o.method = method;
    for (int threads : {1, 2}) {
      tbb::task_arena arena(threads);
      arena.execute([&] {
        bmm::sample(b, 1, out.mutable_view(), o);  // first call: the scheduler's own setup
        const long before = g_allocations.load();
        for (std::uint64_t seed = 2; seed < 6; ++seed) bmm::sample(b, seed, out.mutable_view(), o);
        const long count = g_allocations.load() - before;  // read before INFO: doctest's INFO allocates
        INFO(label(b, method), " threads ", threads);
        CHECK(count == 0);
      });
    }
  }
}

TEST_CASE("MH: the chains of a block are interleaved lane by lane, start at the mode, and count rejections") {
  // burn-in 0, thinning 1: sample i of a block is chain i mod L after i / L + 1 steps. A rejected
  // step repeats its chain's previous state exactly (the mode for a first step); an accepted one
  // is a fresh proposal, equal to nothing before it with probability 1. So, exactly,
  //   #{i : sample i equals sample i - L of its block} + #{first-round samples at the mode}
  //     = rejected steps = proposals - accepted,
  // while neighbours i, i + 1 (different chains) coincide only where both are still at the mode.
  const Bingham b = make_bingham(-900, -480, -27);
  SamplingOptions o;
  o.method = SamplingMethod::metropolis_hastings;
  o.burn_in = 0;
  o.block_size = 100;  // not a multiple of L: the last round of each block is partial
  const std::size_t n = 100 * 300 + 37;
  bmm::QuaternionArray<double> out(n);
  const bmm::SamplingSummary s = bmm::sample(b, 17, out.mutable_view(), o);
  const bmm::Quaternion mode = b.mode_quaternion();
  constexpr std::size_t L = bmm::kSamplingLanes;
  std::size_t repeats = 0, neighbours_equal = 0;
  for (std::size_t begin = 0; begin < n; begin += o.block_size) {
    const std::size_t count = std::min(o.block_size, n - begin);
    for (std::size_t i = 0; i < count; ++i) {
      const bmm::Quaternion& q = out[begin + i];
      repeats += i < L ? q == mode : q == out[begin + i - L];
      if (i >= L && i + 1 < count) neighbours_equal += q == out[begin + i + 1] && !(q == mode);
    }
  }
  INFO("repeats ", repeats, ", rejected ", s.proposals - s.accepted);
  CHECK(s.proposals == n);
  CHECK(repeats == s.proposals - s.accepted);
  CHECK(neighbours_equal == 0);
  // About half the steps are rejected at this K (acceptance ~0.53): the identity is not vacuous.
  CHECK(repeats > n / 4);
}

// --- the isotropic sampler ---------------------------------------------------------------------------

namespace {

/// CDF of the angle phi = acos |m . x| in [0, pi/2] under an isotropic B(k (1, 1, 1)): density
/// proportional to sin^2 phi exp(k sin^2 phi) (the S^3 volume element sin^2 phi dphi dOmega times the
/// density exp(k (1 - (m . x)^2))). Simpson's rule on a uniform grid, linear interpolation between nodes.
class IsotropicAngleCdf {
 public:
  explicit IsotropicAngleCdf(double k, int intervals = 40000) : h_(std::numbers::pi / 2 / intervals), cdf_(intervals + 1) {
    const auto f = [k](double phi) { const double s = std::sin(phi); return s * s * std::exp(k * s * s); };
    cdf_[0] = 0;
    for (int i = 0; i < intervals; ++i) {
      const double a = i * h_;
      cdf_[i + 1] = cdf_[i] + h_ / 6 * (f(a) + 4 * f(a + h_ / 2) + f(a + h_));
    }
    for (double& c : cdf_) c /= cdf_.back();
  }
  double operator()(double phi) const {
    const double t = std::clamp(phi / h_, 0.0, static_cast<double>(cdf_.size() - 1));
    const auto i = std::min(static_cast<std::size_t>(t), cdf_.size() - 2);
    return cdf_[i] + (t - static_cast<double>(i)) * (cdf_[i + 1] - cdf_[i]);
  }

 private:
  double h_;
  std::vector<double> cdf_;
};

}  // namespace

TEST_CASE("sample_isotropic: the angle to the mode passes Kolmogorov-Smirnov, the scatter matches the moments") {
  const std::size_t n = 200000;
  for (const double k : {-2000.0, -150.0, -3.0, -0.05}) {
    const Bingham b(Eigen::Vector3d(k, k, k), fixed_basis());
    CAPTURE(k);
    REQUIRE(bmm::is_isotropic(b));
    const bmm::QuaternionArray<double> q = [&] {
      bmm::QuaternionArray<double> a(n);
      const bmm::SamplingSummary summary = bmm::sample_isotropic(b, 11, a.mutable_view());
      CHECK(summary.samples == n);
      CHECK(summary.accepted == n);
      CHECK(summary.proposals >= n);
      if (k <= -1000) CHECK(summary.acceptance_rate() > 0.98);
      return a;
    }();
    const Eigen::Vector4d mode = b.mode();
    const IsotropicAngleCdf cdf(k);
    std::vector<double> phi(n);
    Eigen::Matrix4d sum = Eigen::Matrix4d::Zero(), sum_sq = Eigen::Matrix4d::Zero();
    double worst_norm = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector4d x = q[i].wxyz();
      worst_norm = std::max(worst_norm, std::abs(x.norm() - 1));
      phi[i] = std::acos(std::min(1.0, std::abs(mode.dot(x))));
      const Eigen::Matrix4d xx = x * x.transpose();
      sum += xx;
      sum_sq += xx.cwiseProduct(xx);
    }
    CHECK(worst_norm < 1e-14);
    std::sort(phi.begin(), phi.end());
    double d = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double F = cdf(phi[i]);
      d = std::max({d, F - static_cast<double>(i) / n, static_cast<double>(i + 1) / n - F});
    }
    CHECK(std::sqrt(static_cast<double>(n)) * d < kKsCritical);
    // The scatter E[x x^T] = V diag(m) V^T, the moments from the normalizer's derivatives.
    const Eigen::Matrix4d expected = b.scatter();
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) {
        const double mean = sum(i, j) / n;
        const double se = std::sqrt(std::max(0.0, sum_sq(i, j) / n - mean * mean) / n);
        CAPTURE(i);
        CAPTURE(j);
        CHECK(std::abs(mean - expected(i, j)) <= kSigmas * se + 1e-15);
      }
  }
}

TEST_CASE("sample_isotropic: bit-identical on 1 and 2 threads, a prefix per block, and refuses a non-isotropic K") {
  const Bingham b(Eigen::Vector3d(-2000, -2000, -2000), fixed_basis());
  bmm::QuaternionArray<double> one(20000), two(20000), shorter(4096 + 100);
  tbb::task_arena arena1(1), arena2(2);
  arena1.execute([&] { bmm::sample_isotropic(b, 5, one.mutable_view()); });
  arena2.execute([&] { bmm::sample_isotropic(b, 5, two.mutable_view()); });
  bmm::sample_isotropic(b, 5, shorter.mutable_view());
  bool same = true, prefix = true;
  for (std::size_t i = 0; i < one.size(); ++i) same = same && one[i].wxyz() == two[i].wxyz();
  for (std::size_t i = 0; i < 4096; ++i) prefix = prefix && one[i].wxyz() == shorter[i].wxyz();
  CHECK(same);
  CHECK(prefix);
  CHECK_THROWS_WITH_AS(bmm::sample_isotropic(make_bingham(-10, -2, -1), 1, one.mutable_view()),
                       doctest::Contains("not isotropic"), std::invalid_argument);
  CHECK_THROWS_AS(bmm::sample_isotropic(Bingham::uniform(), 1, one.mutable_view()), std::invalid_argument);
  CHECK(!bmm::is_isotropic(Bingham::uniform()));
}
