// Resampler::offspring_counts: each particle's copy count, the same draw as resample() (counted from
// its ancestors, independently here), for every scheme, sizes M' != M, zero weights, several blocks,
// on 1 and 2 threads; the distinct ancestors per block; no allocation after reserve(); the input checks.
#include "bmm/engine/resampling.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <random>
#include <span>
#include <vector>

using namespace bmm;

// Every allocation of this test program is counted (g_allocations).
#include "counting_allocator.hpp"

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr ResamplingScheme kSchemes[] = {ResamplingScheme::systematic, ResamplingScheme::multinomial,
                                         ResamplingScheme::stratified, ResamplingScheme::residual};

/// Log-weights N(-300, sd^2) (an offset: the max shift's job), a share of them -inf.
std::vector<double> random_log_weights(std::size_t n, std::mt19937_64& rng, double sd, double zero_share) {
  std::normal_distribution<double> normal(0.0, sd);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> l(n);
  for (double& x : l) x = unit(rng) < zero_share ? -kInf : normal(rng) - 300.0;
  return l;
}

/// The copies of each particle among `ancestors` (a plain histogram).
std::vector<std::uint32_t> histogram(const std::vector<std::uint32_t>& ancestors, std::size_t n) {
  std::vector<std::uint32_t> c(n, 0);
  for (std::uint32_t a : ancestors) ++c.at(a);
  return c;
}

}  // namespace

TEST_CASE("offspring_counts is resample() counted: every scheme, M' != M, zero weights, 1 and 2 threads") {
  std::mt19937_64 rng(2027);
  struct Case {
    std::size_t n, m, block;
    double sd, zero_share;
  };
  // Flat and peaked weights (sd 3: an ESS of ~1% of M, most particles without offspring), fewer and
  // more outputs than particles, block sizes that do and do not divide the sizes.
  const Case cases[] = {{1, 5, 64, 1.0, 0.0},          {37, 37, 64, 1.0, 0.2},      {1000, 1000, 64, 0.1, 0.0},
                        {5000, 3001, 256, 3.0, 0.1},   {4096, 9000, 1024, 1.5, 0.5}, {100000, 100000, 4096, 3.0, 0.05},
                        {70001, 65536, 4096, 0.0, 0.0}};
  for (const Case& c : cases) {
    const std::vector<double> log_w = random_log_weights(c.n, rng, c.sd, c.zero_share);
    for (const ResamplingScheme scheme : kSchemes) {
      CAPTURE(to_string(scheme));
      CAPTURE(c.n);
      CAPTURE(c.m);
      Resampler resampler({.scheme = scheme, .block_size = c.block});
      std::vector<std::uint32_t> ancestors(c.m);
      const ResamplingSummary a = resampler.resample(log_w, 17, 3, ancestors);
      const std::vector<std::uint32_t> expected = histogram(ancestors, c.n);
      for (const int threads : {1, 2}) {
        CAPTURE(threads);
        std::vector<std::uint32_t> counts(c.n, 12345u);  // garbage: every entry must be written
        ResamplingSummary s;
        tbb::task_arena(threads).execute([&] { s = resampler.offspring_counts(log_w, 17, 3, c.m, counts); });
        CHECK(counts == expected);
        CHECK(std::accumulate(counts.begin(), counts.end(), std::uint64_t{0}) == c.m);
        CHECK(s.effective_sample_size == a.effective_sample_size);
        CHECK(s.log_total_weight == a.log_total_weight);
        CHECK(s.zero_weight == a.zero_weight);
        CHECK(s.offspring == c.m);
        // The distinct ancestors per block, counted independently from the histogram.
        const std::span<const std::size_t> per_block = resampler.distinct_per_block();
        REQUIRE(per_block.size() == (c.n + c.block - 1) / c.block);
        std::size_t distinct = 0;
        for (std::size_t b = 0; b < per_block.size(); ++b) {
          std::size_t k = 0;
          for (std::size_t i = b * c.block; i < std::min(c.n, (b + 1) * c.block); ++i) k += expected[i] > 0;
          CHECK(per_block[b] == k);
          distinct += k;
        }
        CHECK(s.distinct == distinct);
        CHECK(a.distinct == 0);
      }
      // Zero weights never get a copy.
      for (std::size_t i = 0; i < c.n; ++i)
        if (log_w[i] == -kInf) CHECK(expected[i] == 0);
    }
  }
}

TEST_CASE("offspring_counts with zero weights leading, filling and ending blocks") {
  // The systematic counts finish the prefix sums per element (no stored C): the boundary fix of a
  // block's leading zero weights, a block of zero weights only and trailing zeros are its edge cases.
  std::mt19937_64 rng(77);
  std::vector<double> log_w = random_log_weights(1000, rng, 2.0, 0.0);
  for (std::size_t i = 0; i < 1000; ++i)
    if (i < 10 || (i >= 64 && i < 200) || (i >= 256 && i < 260) || i >= 990) log_w[i] = -kInf;
  log_w[700] = -280.0;  // the max in a later block: the earlier blocks are rescaled
  for (const std::size_t m : {std::size_t{7}, std::size_t{1000}, std::size_t{5000}}) {
    CAPTURE(m);
    Resampler resampler({.scheme = ResamplingScheme::systematic, .block_size = 64});
    std::vector<std::uint32_t> ancestors(m);
    resampler.resample(log_w, 5, 1, ancestors);
    const std::vector<std::uint32_t> expected = histogram(ancestors, log_w.size());
    for (const int threads : {1, 2}) {
      std::vector<std::uint32_t> counts(log_w.size(), 99u);
      tbb::task_arena(threads).execute([&] { resampler.offspring_counts(log_w, 5, 1, m, counts); });
      CHECK(counts == expected);
      for (std::size_t i = 0; i < log_w.size(); ++i)
        if (log_w[i] == -kInf) CHECK(counts[i] == 0);
    }
  }
}

TEST_CASE("offspring_counts allocates nothing after reserve(), on 1 and 2 threads") {
  std::mt19937_64 rng(8);
  const std::vector<double> log_w = random_log_weights(50000, rng, 3.0, 0.1);
  std::vector<std::uint32_t> counts(log_w.size());
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler resampler({.scheme = scheme, .block_size = 1024});
    resampler.reserve(log_w.size(), 60000);
    for (const int threads : {1, 2}) {
      tbb::task_arena arena(threads);
      arena.execute([&] { resampler.offspring_counts(log_w, 1, 0, 60000, counts); });  // the arena's set-up
      const long before = g_allocations.load();
      arena.execute([&] {
        for (std::uint64_t seed = 2; seed < 6; ++seed) resampler.offspring_counts(log_w, seed, 0, 60000, counts);
      });
      CHECK(g_allocations.load() - before == 0);
    }
  }
}

TEST_CASE("offspring_counts: bad input throws naming the problem") {
  const double log_w[] = {0.0, 1.0, -kInf, 2.0};
  const double with_nan[] = {0.0, std::nan(""), 1.0, 2.0};
  std::vector<std::uint32_t> counts(4), short_counts(3);
  for (const ResamplingScheme scheme : kSchemes) {
    CAPTURE(to_string(scheme));
    Resampler r({.scheme = scheme});
    CHECK_THROWS_WITH_AS(r.offspring_counts(log_w, 1, 0, 10, short_counts),
                         doctest::Contains("3 counts for 4 particles"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(r.offspring_counts(log_w, 1, 0, 0, counts), doctest::Contains("no offspring"),
                         std::invalid_argument);
    CHECK_THROWS_WITH_AS(r.offspring_counts(with_nan, 1, 0, 10, counts), doctest::Contains("log-weight 1 is NaN"),
                         std::invalid_argument);
  }
}
