// Resampling schemes: unbiased offspring counts (Monte Carlo over many seeds against the exact mean
// M' w_i with each scheme's exact variance), the schemes' count bounds, zero weights, determinism on
// 1 and 2 threads, and the input checks.
#include "bmm/engine/resampling.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <vector>

using namespace bmm;

// Every allocation of this test program is counted (g_allocations), to check paths that allocate nothing.
#include "counting_allocator.hpp"

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr ResamplingScheme kSchemes[] = {ResamplingScheme::systematic, ResamplingScheme::multinomial,
                                         ResamplingScheme::stratified, ResamplingScheme::residual};

/// Normalized weights computed directly (independently of the library's block sums).
std::vector<double> normalized(const std::vector<double>& log_w) {
  double top = -kInf;
  for (double l : log_w) top = std::max(top, l);
  std::vector<double> p(log_w.size());
  double sum = 0;
  for (std::size_t i = 0; i < p.size(); ++i) sum += p[i] = std::exp(log_w[i] - top);
  for (double& x : p) x /= sum;
  return p;
}

/// Exact Var N_i of each scheme for normalized weights p and M' outputs.
std::vector<double> exact_variance(ResamplingScheme scheme, const std::vector<double>& p, std::size_t m) {
  const double md = static_cast<double>(m);
  std::vector<double> v(p.size(), 0.0);
  switch (scheme) {
    case ResamplingScheme::multinomial:  // binomial marginals
      for (std::size_t i = 0; i < p.size(); ++i) v[i] = md * p[i] * (1 - p[i]);
      break;
    case ResamplingScheme::systematic:  // two-point on floor/ceil with mean s: f (1 - f)
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double s = md * p[i], f = s - std::floor(s);
        v[i] = f * (1 - f);
      }
      break;
    case ResamplingScheme::stratified: {  // a Bernoulli(f_k) per stratum k partly covered by [a, b)
      double a = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double b = a + md * p[i];
        for (double k = std::floor(a); k < b; k += 1) {
          const double f = std::min(b, k + 1) - std::max(a, k);
          v[i] += f * (1 - f);
        }
        a = b;
      }
      break;
    }
    case ResamplingScheme::residual: {  // multinomial with R draws on the residuals
      double total_residual = 0, draws = md;
      for (double x : p) {
        total_residual += md * x - std::floor(md * x);
        draws -= std::floor(md * x);
      }
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double r = (md * p[i] - std::floor(md * p[i])) / total_residual;
        v[i] = draws * r * (1 - r);
      }
      break;
    }
  }
  return v;
}

std::vector<double> random_log_weights(std::size_t n, std::mt19937_64& rng, double zero_share) {
  std::normal_distribution<double> normal(0.0, 1.5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> l(n);
  for (double& x : l) x = unit(rng) < zero_share ? -kInf : normal(rng) - 300.0;  // an offset: the max shift's job
  return l;
}

std::vector<std::uint32_t> counts_of(const std::vector<std::uint32_t>& ancestors, std::size_t n) {
  std::vector<std::uint32_t> c(n, 0);
  for (std::uint32_t a : ancestors) ++c.at(a);
  return c;
}

}  // namespace

TEST_CASE("offspring counts are unbiased with each scheme's exact variance and bounds") {
  // 150 particles (1 in 8 of zero weight) in blocks of 64, so the prefix sums cross blocks and the last
  // block is not a multiple of the SIMD width; M' = 150 and 203 (several output blocks).
  std::mt19937_64 rng(20240611);
  const std::size_t n = 150;
  const std::vector<double> log_w = random_log_weights(n, rng, 0.125);
  const std::vector<double> p = normalized(log_w);
  const int seeds = 2000;
  // Per particle, |mean count - M' p_i| <= z sqrt(Var_i / seeds) with z = 5: two-sided normal tail
  // 5.7e-7, times 8 configurations x 150 particles < 1e-3 chance of a false alarm.
  const double z = 5.0;

  for (const ResamplingScheme scheme : kSchemes) {
    for (const std::size_t m : {std::size_t{150}, std::size_t{203}}) {
      CAPTURE(to_string(scheme));
      CAPTURE(m);
      Resampler resampler({.scheme = scheme, .block_size = 64});
      const std::vector<double> var = exact_variance(scheme, p, m);
      std::vector<double> sum(n, 0.0), sum_sq(n, 0.0);
      std::vector<std::uint32_t> ancestors(m);
      bool bounds_ok = true, sorted_ok = true, zeros_ok = true;
      for (int seed = 0; seed < seeds; ++seed) {
        const ResamplingSummary summary = resampler.resample(log_w, 1000 + seed, 7, ancestors);
        REQUIRE(summary.offspring == m);
        sorted_ok = sorted_ok && std::is_sorted(ancestors.begin(), ancestors.end());
        const std::vector<std::uint32_t> c = counts_of(ancestors, n);
        for (std::size_t i = 0; i < n; ++i) {
          sum[i] += c[i];
          sum_sq[i] += double(c[i]) * c[i];
          const double s = double(m) * p[i];
          if (log_w[i] == -kInf) zeros_ok = zeros_ok && c[i] == 0;
          // Allowance 1e-9 for the rounding of s near an integer (independent sums vs the library's).
          const double lo = std::floor(s - 1e-9), hi = std::ceil(s + 1e-9);
          switch (scheme) {
            case ResamplingScheme::systematic: bounds_ok = bounds_ok && c[i] >= lo && c[i] <= hi; break;
            case ResamplingScheme::stratified: bounds_ok = bounds_ok && c[i] + 1 >= lo && c[i] <= hi + 1; break;
            case ResamplingScheme::residual: bounds_ok = bounds_ok && c[i] >= lo; break;
            case ResamplingScheme::multinomial: break;
          }
        }
      }
      CHECK(sorted_ok);
      CHECK(zeros_ok);
      CHECK(bounds_ok);
      double emp_var_total = 0, var_total = 0;
      std::size_t worst = 0;
      double worst_z = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const double mean = sum[i] / seeds;
        const double expected = double(m) * p[i];
        const double se = std::sqrt(var[i] / seeds);
        const double zi = std::abs(mean - expected) / std::max(se, 1e-300);
        if (std::abs(mean - expected) > 1e-12 && zi > worst_z) worst_z = zi, worst = i;
        emp_var_total += sum_sq[i] / seeds - mean * mean;
        var_total += var[i];
      }
      CAPTURE(worst);
      CHECK(worst_z <= z);
      // Summed over particles the sample variance is within a few percent of exact (relative
      // standard error ~ sqrt(2 / seeds) / sqrt(particles) < 0.3%); 5% tells the schemes apart
      // (their variances differ by factors of 2-100 here).
      CHECK(emp_var_total == doctest::Approx(var_total).epsilon(0.05));
    }
  }
}

TEST_CASE("zero weights and weights below the double range are never chosen") {
  std::mt19937_64 rng(77);
  const std::size_t n = 1000;
  std::vector<double> log_w = random_log_weights(n, rng, 0.7);
  log_w.front() = log_w.back() = -kInf;
  log_w[500] = 0.0;
  log_w[501] = -800.0;  // exp(-800) underflows to 0: weight zero in double
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler resampler({.scheme = scheme, .block_size = 128});
    for (const std::size_t m : {std::size_t{1000}, std::size_t{3000}, std::size_t{1}}) {
      std::vector<std::uint32_t> ancestors(m);
      bool ok = true;
      for (int seed = 0; seed < 50; ++seed) {
        const ResamplingSummary summary = resampler.resample(log_w, seed, 0, ancestors);
        CHECK(summary.zero_weight == static_cast<std::size_t>(std::count(log_w.begin(), log_w.end(), -kInf)));
        for (std::uint32_t a : ancestors) ok = ok && a < n && log_w[a] > -700.0;
      }
      CHECK(ok);
    }
  }
}

TEST_CASE("one positive weight takes every output, one particle gives M' copies") {
  std::vector<double> log_w(300, -kInf);
  log_w[123] = 5.0;
  const double one[] = {-3.0};
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    std::vector<std::uint32_t> ancestors(257);
    const ResamplingSummary s = resample(log_w, 3, 4, ancestors, {.scheme = scheme, .block_size = 64});
    CHECK(std::all_of(ancestors.begin(), ancestors.end(), [](std::uint32_t a) { return a == 123; }));
    CHECK(s.effective_sample_size == doctest::Approx(1.0));
    CHECK(s.log_total_weight == doctest::Approx(5.0));
    resample(one, 3, 4, ancestors, {.scheme = scheme});
    CHECK(std::all_of(ancestors.begin(), ancestors.end(), [](std::uint32_t a) { return a == 0; }));
  }
}

TEST_CASE("effective sample size, total weight, and invariance to an exact offset") {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> eighths(-400, 0);
  std::vector<double> log_w(5000), shifted(5000);
  for (std::size_t i = 0; i < log_w.size(); ++i) {
    log_w[i] = eighths(rng) / 8.0;  // few bits: l - max and (l + 1024) - (max + 1024) are both exact
    shifted[i] = log_w[i] + 1024.0;
  }
  double sum = 0, sum_sq = 0, top = 0;
  for (double l : log_w) top = std::max(top, l);
  for (double l : log_w) sum += std::exp(l - top), sum_sq += std::exp(2 * (l - top));
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler resampler({.scheme = scheme, .block_size = 256});
    std::vector<std::uint32_t> a(4321), b(4321);
    const ResamplingSummary s = resampler.resample(log_w, 11, 2, a);
    const ResamplingSummary t = resampler.resample(shifted, 11, 2, b);
    CHECK(a == b);
    CHECK(s.effective_sample_size == doctest::Approx(sum * sum / sum_sq).epsilon(1e-12));
    CHECK(s.log_total_weight == doctest::Approx(top + std::log(sum)).epsilon(1e-13));
    CHECK(t.log_total_weight == doctest::Approx(1024.0 + top + std::log(sum)).epsilon(1e-13));
  }
}

TEST_CASE("the same seed gives the same ancestors on 1 and 2 threads, a reused Resampler forgets") {
  std::mt19937_64 rng(99);
  const std::size_t n = 100000;
  const std::vector<double> log_w = random_log_weights(n, rng, 0.05);
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler resampler({.scheme = scheme});
    std::vector<std::uint32_t> one(n), two(n), other(n);
    tbb::task_arena(1).execute([&] { resampler.resample(log_w, 42, 9, one); });
    tbb::task_arena(2).execute([&] { resampler.resample(log_w, 42, 9, two); });
    CHECK(one == two);
    resampler.resample(log_w, 43, 9, other);
    CHECK(one != other);  // the seed matters
    // After a call of another size, the scratch holds nothing that changes the result.
    const std::vector<double> small(log_w.begin(), log_w.begin() + 777);
    std::vector<std::uint32_t> reused(500), fresh(500);
    resampler.resample(small, 1, 1, reused);
    Resampler({.scheme = scheme}).resample(small, 1, 1, fresh);
    CHECK(reused == fresh);
  }
}

TEST_CASE("after reserve() a call allocates nothing, on 1 and 2 threads") {
  std::mt19937_64 rng(8);
  const std::vector<double> log_w = random_log_weights(50000, rng, 0.1);
  std::vector<std::uint32_t> ancestors(60000);
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler resampler({.scheme = scheme, .block_size = 1024});
    resampler.reserve(log_w.size(), ancestors.size());
    for (const int threads : {1, 2}) {
      tbb::task_arena arena(threads);
      arena.execute([&] { resampler.resample(log_w, 1, 0, ancestors); });  // the arena's own set-up
      const long before = g_allocations.load();
      arena.execute([&] {
        for (std::uint64_t seed = 2; seed < 6; ++seed) resampler.resample(log_w, seed, 0, ancestors);
      });
      CHECK(g_allocations.load() - before == 0);
    }
  }
  // Without reserve(), only the first call allocates (and the counter does count it).
  Resampler lazy;
  const long start = g_allocations.load();
  lazy.resample(log_w, 1, 0, ancestors);
  CHECK(g_allocations.load() - start > 0);
  const long before = g_allocations.load();
  lazy.resample(log_w, 2, 0, ancestors);
  CHECK(g_allocations.load() - before == 0);
}

TEST_CASE("bad input throws naming the problem") {
  std::vector<std::uint32_t> out(4);
  const double with_nan[] = {0.0, 1.0, -kInf, std::nan(""), 2.0};
  const double with_inf[] = {0.0, 1.0, -kInf, 0.0, 2.0, kInf};
  const double all_zero[] = {-kInf, -kInf, -kInf, -kInf};
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler r({.scheme = scheme});
    CHECK_THROWS_WITH_AS(r.resample(with_nan, 1, 0, out), doctest::Contains("log-weight 3 is NaN"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(r.resample(with_inf, 1, 0, out), doctest::Contains("log-weight 5 is +inf"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(r.resample(all_zero, 1, 0, out), doctest::Contains("every one of the 4 log-weights is -inf"),
                         std::invalid_argument);
    CHECK_THROWS_WITH_AS(r.resample({}, 1, 0, out), doctest::Contains("no particles"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(r.resample(with_nan, 1, 0, {}), doctest::Contains("no offspring"), std::invalid_argument);
  }
  CHECK_THROWS_WITH_AS(Resampler({.block_size = 10}), doctest::Contains("block_size must be in [64, 2^24] (got 10)"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(Resampler({.scheme = static_cast<ResamplingScheme>(9)}), doctest::Contains("scheme must be"),
                       std::invalid_argument);
  CHECK(ResamplingOptions{}.IsValid());
}

// The vector pass checks whole registers and the scalar loop the tail: a NaN or +inf must be found in
// every lane position of every register, in the tail, and in every block.
TEST_CASE("bad log-weights are found in every lane, register, tail and block") {
  constexpr std::size_t kBlock = 64;
  constexpr std::size_t n = 2 * kBlock + 29;  // two whole blocks and a third with a partial register
  std::vector<double> log_w(n);
  for (std::size_t i = 0; i < n; ++i) log_w[i] = -0.01 * static_cast<double>(i % 7);
  log_w[5] = -kInf;
  std::vector<std::uint32_t> ancestors(n), counts(n);
  const double bad_values[] = {std::nan(""), -std::nan(""), kInf};
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler r({.scheme = scheme, .block_size = kBlock});
    for (const double bad : bad_values) {
      const std::string expected = std::isnan(bad) ? "is NaN" : "is +inf";
      for (std::size_t p = 0; p < n; ++p) {
        if (p == 5) continue;
        CAPTURE(p);
        std::vector<double> w = log_w;
        w[p] = bad;
        const std::string name = "log-weight " + std::to_string(p) + " " + expected;
        CHECK_THROWS_WITH_AS(r.resample(w, 1, 0, ancestors), doctest::Contains(name.c_str()), std::invalid_argument);
        CHECK_THROWS_WITH_AS(r.offspring_counts(w, 1, 0, n, counts), doctest::Contains(name.c_str()),
                             std::invalid_argument);
      }
    }
    // Still usable afterwards, and the clean input passes.
    CHECK_NOTHROW(r.resample(log_w, 1, 0, ancestors));
  }
}
