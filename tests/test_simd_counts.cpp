// The integer SIMD steps of resampling (kernels/internal/simd_counts.hpp) against scalar references:
// every length 0-70 (SIMD body and tails), counts with long runs and jumps.
#include "simd_counts.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

TEST_CASE("running_max_u32 equals a scalar running maximum, every length") {
  std::mt19937_64 rng(3);
  for (std::size_t n = 0; n <= 70; ++n) {
    CAPTURE(n);
    std::vector<std::uint32_t> o(n);
    for (auto& x : o) x = static_cast<std::uint32_t>(rng() % 7 == 0 ? rng() : rng() % 50);
    std::vector<std::uint32_t> expected(n);
    std::uint32_t running = 0;
    for (std::size_t j = 0; j < n; ++j) expected[j] = running = std::max(running, o[j]);
    bmm::simd::running_max_u32(o.data(), n);
    CHECK(o == expected);
  }
}

TEST_CASE("adjacent_differences_u32x8 plus the scalar tail equals the scalar differences") {
  std::mt19937_64 rng(5);
  for (std::size_t n = 0; n <= 70; ++n) {
    CAPTURE(n);
    // A nondecreasing N with runs (zero differences) and jumps.
    std::vector<std::uint32_t> N(n);
    std::uint32_t value = 10;
    for (auto& x : N) x = value += (rng() % 3 == 0) ? static_cast<std::uint32_t>(rng() % 9) : 0u;
    const std::uint32_t first_previous = 7;
    std::vector<std::uint32_t> expected(n);
    std::size_t expected_nonzero = 0;
    std::uint32_t p = first_previous;
    for (std::size_t i = 0; i < n; ++i) {
      expected[i] = N[i] - p;
      expected_nonzero += N[i] != p;
      p = N[i];
    }
    std::vector<std::uint32_t> c(n, 999);
    alignas(64) std::uint32_t v[8];
    std::size_t i = 0;
    std::uint32_t previous = first_previous;
    std::size_t nonzero = bmm::simd::adjacent_differences_u32x8(
        [&](std::size_t at, std::uint32_t* out) { std::copy(N.begin() + at, N.begin() + at + 8, out); }, i, n,
        c.data(), previous, v);
    for (; i < n; ++i) {  // the caller's scalar loop
      c[i] = N[i] - previous;
      nonzero += N[i] != previous;
      previous = N[i];
    }
    CHECK(c == expected);
    CHECK(nonzero == expected_nonzero);
  }
}
