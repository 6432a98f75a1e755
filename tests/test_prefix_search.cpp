// first_prefix_above (bmm/kernels/prefix_search.hpp) against the scalar scan its contract states,
// for ranges of every length around the AVX-512 width (8) and targets at, between and beyond the sums.
#include "bmm/kernels/prefix_search.hpp"

#include <doctest/doctest.h>

#include <cstddef>
#include <random>
#include <vector>

namespace {

std::size_t reference(const std::vector<double>& prefix, std::size_t begin, std::size_t end, double base, double t) {
  for (std::size_t k = begin; k < end; ++k)
    if (base + prefix[k] > t) return k;
  return end - 1;
}

}  // namespace

TEST_CASE("first_prefix_above returns the scalar scan's index for every range length and target") {
  std::mt19937_64 rng(18);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::size_t checked = 0;
  for (std::size_t n = 1; n <= 41; ++n) {
    std::vector<double> prefix(n);
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) {
      // Repeated sums (weight 0) as well as increasing ones.
      if (uniform(rng) < 0.7) sum += uniform(rng);
      prefix[k] = sum;
    }
    const double base = uniform(rng) * 10;
    for (std::size_t begin = 0; begin < n; ++begin) {
      std::vector<double> targets = {base - 1, base + sum + 1};
      for (std::size_t k = begin; k < n; ++k) {
        targets.push_back(base + prefix[k]);  // exactly at a sum: that one is not above it
        targets.push_back(base + prefix[k] - 1e-9);
      }
      for (int r = 0; r < 8; ++r) targets.push_back(base + uniform(rng) * sum);
      for (const double t : targets) {
        CAPTURE(n);
        CAPTURE(begin);
        CAPTURE(t);
        CHECK(bmm::first_prefix_above(prefix.data(), begin, n, base, t) == reference(prefix, begin, n, base, t));
        ++checked;
      }
    }
  }
  CHECK(checked > 10000);
}
