// The in-place MixtureReducer::reduce makes no heap allocation once the reducer and the output
// mixture have seen a mixture of that size: the M+R filter step relies on it. Every operator new of
// this program is counted (the replaceable allocation functions; the array and aligned forms use
// the library's defaults on top of these).
#include "bmm/engine/reduction.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "counting_allocator.hpp"  // g_allocations: every allocation of this program

using namespace bmm;

namespace {

BinghamMixture random_mixture(std::size_t n, std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> k(lo, hi), w(0.2, 1.0);
  std::vector<double> weights(n);
  std::vector<Bingham> components;
  for (std::size_t i = 0; i < n; ++i) {
    weights[i] = w(rng);
    components.emplace_back(Eigen::Vector3d(k(rng), k(rng), k(rng)), test::random_basis(rng));
  }
  return BinghamMixture::from_unnormalized(std::move(weights), std::move(components));
}

/// Eq. 13: every pair's normalized product, weighted alpha_i beta_j Int B_i B_j.
BinghamMixture product(const BinghamMixture& a, const BinghamMixture& b) {
  std::vector<double> log_w;
  std::vector<Bingham> c;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) {
      const BinghamProduct p = multiply(a.component(i), b.component(j));
      log_w.push_back(std::log(a.weight(i)) + std::log(b.weight(j)) + p.log_integral);
      c.push_back(p.product);
    }
  return BinghamMixture::from_log_weights(log_w, std::move(c));
}

}  // namespace

TEST_CASE("reduce(mixture, n_max, out): no heap allocation after the first call of a size") {
  std::mt19937_64 rng(5150);
  // A 28 x 10 product (280 components, the M+R posterior before reduction) and a second one of the
  // same size, so the later calls do not just repeat the first input.
  const BinghamMixture first = product(random_mixture(28, rng, -300, -5), random_mixture(10, rng, -300, -5));
  const BinghamMixture second = product(random_mixture(28, rng, -300, -5), random_mixture(10, rng, -300, -5));
  const BinghamMixture small = random_mixture(6, rng, -100, -5);  // fits: the copy path
  RunnallsReducer runnalls({.negligible_weight = 0});
  PruningReducer pruning;
  for (MixtureReducer* reducer : {static_cast<MixtureReducer*>(&runnalls), static_cast<MixtureReducer*>(&pruning)}) {
    CAPTURE(reducer->name());
    for (const int threads : {1, 2}) {
      CAPTURE(threads);
      tbb::task_arena arena(threads);
      BinghamMixture out;
      arena.execute([&] {
        reducer->reduce(first, 10, out);  // sizes the work space and `out`
        reducer->reduce(small, 10, out);
        reducer->reduce(first, 10, out);
      });
      const long before = g_allocations.load();
      arena.execute([&] {
        reducer->reduce(second, 10, out);
        reducer->reduce(first, 10, out);
        reducer->reduce(second, 10, out);
      });
      CHECK(g_allocations.load() - before == 0);
      CHECK(out.size() == 10);
      if (reducer == &runnalls) CHECK(reducer->summary().merges == 270);
    }
  }
  // reserve() instead of a first call: the reducer does not allocate (out was sized above).
  RunnallsReducer reserved;
  reserved.reserve(280);
  BinghamMixture out;
  out.reserve(280);
  const long before_reserved = g_allocations.load();
  reserved.reduce(first, 10, out);  // out is resized to 10 components within its reservation
  CHECK(g_allocations.load() - before_reserved == 0);
  // The counter counts: a fresh reducer does allocate on its first call.
  RunnallsReducer fresh;
  const long start = g_allocations.load();
  BinghamMixture out2 = fresh.reduce(first, 10);
  CHECK(g_allocations.load() - start > 0);
  CHECK(out2.size() == 10);
}

TEST_CASE("reduce(mixture, n_max, out) gives what the returning form gives, and rejects out == mixture") {
  std::mt19937_64 rng(6);
  const BinghamMixture input = random_mixture(40, rng, -400, -10);
  RunnallsReducer a, b;
  BinghamMixture into = random_mixture(3, rng, -10, -1);  // previous contents are replaced
  a.reduce(input, 7, into);
  const BinghamMixture returned = b.reduce(input, 7);
  REQUIRE(into.size() == returned.size());
  for (std::size_t i = 0; i < into.size(); ++i) {
    CHECK(into.weight(i) == returned.weight(i));
    CHECK(into.component(i).kappa() == returned.component(i).kappa());
    CHECK(into.component(i).basis() == returned.component(i).basis());
  }
  BinghamMixture self = input;
  CHECK_THROWS_WITH_AS(a.reduce(self, 3, self), doctest::Contains("output mixture is the input"), std::invalid_argument);
  PruningReducer p;
  CHECK_THROWS_WITH_AS(p.reduce(self, 3, self), doctest::Contains("output mixture is the input"), std::invalid_argument);
}
