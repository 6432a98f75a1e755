// accumulate_second_moments (bmm/kernels/moments.hpp) on every supported SIMD target against a
// long double reference, for lengths around every register width (tails included) and weights with
// zeros. Bound: a sum of n rounded products has error <= (n + 1) eps sum |f x_a x_b| (recursive
// summation; the lanes' partial sums and their final addition are such a sum in another order).
#include "bmm/kernels/moments.hpp"
#include "bmm/kernels/simd_target.hpp"

#include "forced_simd_target.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

TEST_CASE("accumulate_second_moments adds the weighted monomials on every target, tails included") {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  std::mt19937_64 rng(31);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (const bmm::SimdTarget target : bmm::simd_targets_supported()) {
    CAPTURE(bmm::simd_target_name(target));
    const bmm::test::ForcedSimdTarget forced(target);
    for (std::size_t n : {0u, 1u, 2u, 3u, 5u, 7u, 8u, 9u, 15u, 16u, 17u, 31u, 33u, 1000u}) {
      CAPTURE(n);
      bmm::QuaternionArray<double> q(n);
      std::vector<double> f(n);
      for (std::size_t i = 0; i < n; ++i) {
        double v[4], norm = 0;
        for (double& x : v) {
          x = normal(rng);
          norm += x * x;
        }
        norm = std::sqrt(norm);
        q.set(i, {v[0] / norm, v[1] / norm, v[2] / norm, v[3] / norm});
        f[i] = uniform(rng) < 0.2 ? 0.0 : uniform(rng);
      }
      bmm::SecondMomentSums m;
      m.weight = 1.5;  // the kernel adds to what is there
      m.count = 2;
      bmm::accumulate_second_moments(q.view(), f.data(), m);
      long double weight = 1.5, squares = 0, s[10] = {}, bound[10] = {}, bound_w = 0, bound_sq = 0;
      std::size_t count = 2;
      for (std::size_t i = 0; i < n; ++i) {
        const auto x = q[i];
        const long double c[4] = {x.w, x.x, x.y, x.z};
        int k = 0;
        for (int a = 0; a < 4; ++a)
          for (int b = a; b < 4; ++b, ++k) {
            s[k] += f[i] * c[a] * c[b];
            bound[k] += std::abs(f[i] * c[a] * c[b]);
          }
        weight += f[i];
        bound_w += f[i];
        squares += static_cast<long double>(f[i]) * f[i];
        bound_sq += static_cast<long double>(f[i]) * f[i];
        count += f[i] > 0;
      }
      const double tol = (static_cast<double>(n) + 2) * eps;
      CHECK(m.count == count);
      CHECK(std::abs(m.weight - static_cast<double>(weight)) <= tol * static_cast<double>(bound_w + 1.5));
      CHECK(std::abs(m.squares - static_cast<double>(squares)) <= tol * static_cast<double>(bound_sq));
      for (int k = 0; k < 10; ++k) {
        CAPTURE(k);
        CHECK(std::abs(m.s[k] - static_cast<double>(s[k])) <= tol * static_cast<double>(bound[k]) + 1e-300);
      }
    }
  }
}
