// compact_copied_particles (kernels/compaction.hpp) against a plain scalar reference: every block
// length from 0 to 70 (SIMD body and tails), counts with runs of zeros, all-zero and all-nonzero
// blocks, and the scratch slot that takes the writes past the block's end.
#include "bmm/kernels/compaction.hpp"

#include <doctest/doctest.h>

#include <cstdint>
#include <random>
#include <vector>

using namespace bmm;

TEST_CASE("compact_copied_particles equals the scalar reference, every length and zero pattern") {
  std::mt19937_64 rng(12);
  for (std::size_t n = 0; n <= 70; ++n) {
    for (const double zero_share : {0.0, 0.3, 0.7, 1.0}) {
      CAPTURE(n);
      CAPTURE(zero_share);
      QuaternionArray<double> in(n);
      std::vector<std::uint32_t> counts(n);
      std::uniform_real_distribution<double> u(-1, 1);
      std::bernoulli_distribution zero(zero_share);
      for (std::size_t i = 0; i < n; ++i) {
        in.set(i, {u(rng), u(rng), u(rng), u(rng)});
        counts[i] = zero(rng) ? 0u : static_cast<std::uint32_t>(1 + rng() % 5);
      }
      // The reference: a plain loop over the kept particles.
      std::vector<double> w, x, y, z, mult;
      for (std::size_t i = 0; i < n; ++i)
        if (counts[i] > 0) {
          const auto q = in[i];
          w.push_back(q.w), x.push_back(q.x), y.push_back(q.y), z.push_back(q.z);
          mult.push_back(counts[i]);
        }
      const std::size_t k0 = 3, end = k0 + w.size(), scratch = end + 9;  // 9 slots that must stay untouched
      const double sentinel = 42;
      QuaternionArray<double> out(scratch + 1);
      std::vector<double> multiplicity(scratch + 1, sentinel);
      for (std::size_t k = 0; k < out.size(); ++k) out.set(k, {sentinel, sentinel, sentinel, sentinel});
      compact_copied_particles(counts.data(), in.view(), 0, n, k0, end, scratch, out.mutable_view(), multiplicity.data());
      for (std::size_t k = 0; k < w.size(); ++k) {
        CAPTURE(k);
        CHECK(out[k0 + k].w == w[k]);
        CHECK(out[k0 + k].x == x[k]);
        CHECK(out[k0 + k].y == y[k]);
        CHECK(out[k0 + k].z == z[k]);
        CHECK(multiplicity[k0 + k] == mult[k]);
      }
      // Nothing outside the block's slots and its scratch slot is written.
      for (std::size_t k = 0; k < out.size(); ++k) {
        if (k >= k0 && k < end) continue;
        if (k == scratch) continue;
        CAPTURE(k);
        CHECK(out[k].w == sentinel);
        CHECK(out[k].z == sentinel);
        CHECK(multiplicity[k] == sentinel);
      }
    }
  }
}
