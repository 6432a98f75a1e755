// Mixture operations: the product of two mixtures (eq. 13), sampling from a mixture, component
// counts, and MAP extraction with refinement.
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_product.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include "skip.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

using namespace bmm;

namespace {

constexpr double kDeg = 180 / std::numbers::pi;

using test::basis_with_mode;

double angle_deg(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  return angular_distance_deg(Quaternion::from_wxyz(a.normalized()), Quaternion::from_wxyz(b.normalized()));
}

/// Rotation of `angle_rad` about `axis` as a unit quaternion (w, x, y, z).
Eigen::Vector4d axis_angle(const Eigen::Vector3d& axis, double angle_rad) {
  const Eigen::Vector3d u = axis.normalized() * std::sin(angle_rad / 2);
  return Eigen::Vector4d(std::cos(angle_rad / 2), u.x(), u.y(), u.z());
}

bool same_bits(QuaternionSpan<double> a, QuaternionSpan<double> b) {
  const std::size_t n = a.size();
  return n == b.size() && std::memcmp(a.w.data(), b.w.data(), n * 8) == 0 &&
         std::memcmp(a.x.data(), b.x.data(), n * 8) == 0 && std::memcmp(a.y.data(), b.y.data(), n * 8) == 0 &&
         std::memcmp(a.z.data(), b.z.data(), n * 8) == 0;
}

BinghamMixture three_components(std::mt19937_64& rng) {
  return BinghamMixture({0.5, 0.3, 0.2}, {Bingham({-20, -8, -2}, test::random_basis(rng)),
                                          Bingham({-15, -15, 0}, test::random_basis(rng)), Bingham::uniform()});
}

}  // namespace

// ---- product ----------------------------------------------------------------------------------

TEST_CASE("mixture product density is the pointwise product over its integral (eq. 13)") {
  std::mt19937_64 rng(8101);
  const BinghamMixture a = three_components(rng);
  const BinghamMixture b({0.6, 0.4}, {Bingham({-25, -25, -25}, test::random_basis(rng)),
                                      Bingham({-30, -4, 0}, test::random_basis(rng))});
  const BinghamMixture p = multiply(a, b);
  REQUIRE(p.size() == 6);
  // Z by a direct integral over S^3, independent of bmm::multiply's closed form.
  const double Z = test::integrate_sphere([&](const Eigen::Vector4d& x) { return std::exp(a.log_density(x) + b.log_density(x)); }, 128, 128);
  CHECK(log_product_integral(a, b) == doctest::Approx(std::log(Z)).epsilon(1e-10));
  double worst = 0;
  for (int t = 0; t < 200; ++t) {
    const Eigen::Vector4d x = test::random_unit(rng);
    const double expected = a.log_density(x) + b.log_density(x) - std::log(Z);
    worst = std::max(worst, std::abs(p.log_density(x) - expected));
  }
  MESSAGE("max |log P - (log A + log B - log Z)| over 200 points: " << worst);
  CHECK(worst < 1e-9);
  // Normalization by a direct integral of P itself.
  const double mass = test::integrate_sphere([&](const Eigen::Vector4d& x) { return std::exp(p.log_density(x)); }, 128, 128);
  CHECK(std::abs(mass - 1) < 1e-10);
  // The SIMD batch form of the product mixture agrees too (its own contract is tested elsewhere).
  QuaternionArray<double> q(64);
  for (std::size_t i = 0; i < q.size(); ++i) q.set(i, Quaternion::from_wxyz(test::random_unit(rng)));
  std::vector<double> out(q.size());
  p.log_density(q.view(), std::span<double>(out));
  for (std::size_t i = 0; i < q.size(); ++i) CHECK(out[i] == doctest::Approx(p.log_density(q[i])).epsilon(1e-12));
}

TEST_CASE("mixture product keeps far-apart pairs in log space and the dropped-integral variant differs") {
  std::mt19937_64 rng(8102);
  // Peaked components far apart: the cross pairs' integrals are ~e^-1464 (product mode half-way,
  // 22.5 degrees on S^3 from each: 2 * 5000 sin^2(22.5 deg)), below the double range of a plain
  // weight product but not of the log weights.
  const Eigen::Vector4d m1 = test::random_unit(rng);
  const Eigen::Vector4d m2 = (Quaternion::from_wxyz(m1) * Quaternion::from_wxyz(axis_angle({0, 0, 1}, std::numbers::pi / 2))).wxyz();
  const Bingham b1({-5000, -5000, -5000}, basis_with_mode(m1)), b2({-5000, -5000, -5000}, basis_with_mode(m2));
  const BinghamMixture a({0.5, 0.5}, {b1, b2});
  const BinghamMixture p = multiply(a, a);
  // Pairs (1,1) and (2,2) share the mass; the cross pairs' weights underflow.
  CHECK(p.weight(0) == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(p.weight(3) == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(p.weight(1) == 0.0);
  CHECK(p.log_weights()[1] == doctest::Approx(-2 * 5000 * std::pow(std::sin(std::numbers::pi / 8), 2)).epsilon(1e-2));  // kept in log space
  CHECK(p.log_weights()[1] == doctest::Approx(p.log_weights()[2]).epsilon(1e-12));

  // Dropped integral: weights alpha_i beta_j, whatever the overlap.
  MixtureProductOptions dropped;
  dropped.weights = MixtureProductWeights::dropped_integral;
  const BinghamMixture d = multiply(a, a, dropped);
  for (std::size_t k = 0; k < 4; ++k) CHECK(d.weight(k) == doctest::Approx(0.25).epsilon(1e-14));
  // Its density is then not proportional to the product A B: pairs that barely overlap get the
  // weight of pairs that coincide, so log(P / (A B)) varies over S^3 (it is -log Z for the exact
  // product).
  const BinghamMixture left = three_components(rng);
  const BinghamMixture right({0.7, 0.3}, {Bingham({-40, -40, -40}, test::random_basis(rng)), Bingham::uniform()});
  const BinghamMixture exact = multiply(left, right), wrong = multiply(left, right, dropped);
  double lo = INFINITY, hi = -INFINITY, lo_exact = INFINITY, hi_exact = -INFINITY;
  for (int t = 0; t < 200; ++t) {
    const Eigen::Vector4d x = test::random_unit(rng);
    const double ratio = wrong.log_density(x) - left.log_density(x) - right.log_density(x);
    const double ratio_exact = exact.log_density(x) - left.log_density(x) - right.log_density(x);
    lo = std::min(lo, ratio);
    hi = std::max(hi, ratio);
    lo_exact = std::min(lo_exact, ratio_exact);
    hi_exact = std::max(hi_exact, ratio_exact);
  }
  CHECK(hi_exact - lo_exact < 1e-9);  // exact: P / (A B) = 1 / Z everywhere
  CHECK(hi - lo > 0.5);               // dropped: not a constant
}

TEST_CASE("mixture product: bad input") {
  const BinghamMixture a(Bingham::uniform());
  MixtureProductOptions bad;
  bad.weights = static_cast<MixtureProductWeights>(7);
  CHECK_THROWS_WITH_AS(multiply(a, a, bad), doctest::Contains("exact or dropped_integral"), std::invalid_argument);
  CHECK_THROWS_AS(multiply(a, BinghamMixture()), std::logic_error);
}

// ---- component counts -------------------------------------------------------------------------

TEST_CASE("systematic component counts: exact sum, within 1 of n alpha_i, unbiased over u") {
  std::mt19937_64 rng(8201);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t N = 1 + trial % 40;
    std::vector<double> w(N);
    for (double& x : w) x = U(rng) < 0.2 ? 0.0 : std::pow(U(rng), 3);
    w[trial % N] += 1e-3;  // a positive sum
    double sum = 0;
    for (double x : w) sum += x;
    const std::size_t n = trial % 7 == 0 ? trial % 3 : static_cast<std::size_t>(1 + 100000 * U(rng));
    std::vector<std::size_t> counts(N);
    systematic_counts(w, n, U(rng) * 0.999 + 0.0005, counts);
    std::size_t total = 0;
    for (std::size_t i = 0; i < N; ++i) {
      total += counts[i];
      CHECK(std::abs(static_cast<double>(counts[i]) - n * w[i] / sum) <= 1 + 1e-9);
      if (w[i] == 0) CHECK(counts[i] == 0);
    }
    CHECK(total == n);
  }
  // E_u[n_i] = n alpha_i: n_i(u) is piecewise constant with at most 2 jumps, so the midpoint rule
  // over K values of u is within 2 / K of the exact mean.
  const std::vector<double> w = {0.1234, 0.5, 0.0066, 0.37};
  const std::size_t n = 997, K = 4000;
  std::vector<double> mean(w.size(), 0);
  std::vector<std::size_t> counts(w.size());
  for (std::size_t k = 0; k < K; ++k) {
    systematic_counts(w, n, (k + 0.5) / K, counts);
    for (std::size_t i = 0; i < w.size(); ++i) mean[i] += static_cast<double>(counts[i]) / K;
  }
  for (std::size_t i = 0; i < w.size(); ++i) CHECK(std::abs(mean[i] - n * w[i]) <= 2.0 / K + 1e-9);

  CHECK_THROWS_WITH_AS(systematic_counts(w, 10, 0.0, counts), doctest::Contains("0 < u < 1"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(systematic_counts(std::vector<double>{0, 0}, 10, 0.5, std::span<std::size_t>(counts).first(2)),
                       doctest::Contains("positive"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(systematic_counts(std::vector<double>{1, -1}, 10, 0.5, std::span<std::size_t>(counts).first(2)),
                       doctest::Contains("weight 1 = -1"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(systematic_counts(w, 10, 0.5, std::span<std::size_t>(counts).first(2)),
                       doctest::Contains("2 counts for 4 weights"), std::invalid_argument);
}

// ---- sampling ---------------------------------------------------------------------------------

TEST_CASE("mixture samples: moments match the mixture scatter sum_i alpha_i S_i") {
  std::mt19937_64 rng(8301);
  const BinghamMixture m = three_components(rng);
  const Eigen::Matrix4d S = m.scatter();
  const std::size_t n = 200000;
  for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
    MixtureSamplingOptions options;
    options.method = method;
    std::vector<std::size_t> counts(m.size());
    QuaternionArray<double> s(n);
    const MixtureSamplingSummary summary = sample(m, 77, s.mutable_view(), counts, options);
    CHECK(summary.samples == n);
    CHECK(summary.components_sampled == 3);
    CHECK(counts == component_counts(m, n, 77));
    // Empirical scatter and the standard error of each entry (i.i.d. estimate from the samples).
    // MH samples are autocorrelated: the error bar is widened by 2 for them, which covers an
    // integrated autocorrelation time up to 4 (a variance inflated 4x). Critical value 5 sigma per entry (10 entries:
    // family-wise false alarm < 1e-5); plus the allocation's deviation from n alpha_i
    // (<= 1 sample per component, i.e. N / n in each entry).
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) {
        double mean = 0, sq = 0;
        for (std::size_t k = 0; k < n; ++k) {
          const auto q = s[k];
          const double v[4] = {q.w, q.x, q.y, q.z};
          mean += v[i] * v[j];
          sq += v[i] * v[j] * v[i] * v[j];
        }
        mean /= n;
        const double sd = std::sqrt((sq / n - mean * mean) / n) * (method == SamplingMethod::exact ? 1.0 : 2.0);
        CAPTURE(i);
        CAPTURE(j);
        CAPTURE(static_cast<int>(method));
        CHECK(std::abs(mean - S(i, j)) <= 5 * sd + 3.0 / n);
      }
  }
}

TEST_CASE("mixture sampling is the same on 1 and 2 threads and components use disjoint streams") {
  std::mt19937_64 rng(8401);
  const BinghamMixture m = three_components(rng);
  for (SamplingMethod method : {SamplingMethod::exact, SamplingMethod::metropolis_hastings}) {
    MixtureSamplingOptions options;
    options.method = method;
    options.block_size = 1000;  // several blocks per component
    QuaternionArray<double> one, two;
    tbb::task_arena(1).execute([&] { one = sample(m, 5, 20011, options); });
    tbb::task_arena(2).execute([&] { two = sample(m, 5, 20011, options); });
    CHECK(same_bits(one.view(), two.view()));
  }
  // Two components with the same distribution: disjoint streams give different samples.
  const Bingham b({-10, -5, -1}, test::random_basis(rng));
  const BinghamMixture twins({0.5, 0.5}, {b, b});
  const QuaternionArray<double> s = sample(twins, 1000, 9);
  std::size_t equal = 0;
  for (std::size_t k = 0; k < 500; ++k) equal += s[k] == s[500 + k];
  CHECK(equal == 0);
  // And component i's slice is bmm::sample with first_stream = i << 32.
  const std::vector<std::size_t> counts = component_counts(twins, 1000, 9);
  const QuaternionArray<double> second = sample(b, counts[1], 9, MixtureSamplingOptions{}.component_options(1));
  CHECK(same_bits(second.view(), s.view().subspan(counts[0], counts[1])));
}

TEST_CASE("mixture sampling: bad input") {
  const BinghamMixture m(Bingham::uniform());
  MixtureSamplingOptions bad;
  bad.thinning = 0;
  CHECK_THROWS_WITH_AS(sample(m, 10, 1, bad), doctest::Contains("MixtureSamplingOptions: SamplingOptions.thinning"),
                       std::invalid_argument);
  QuaternionArray<double> out(10);
  std::vector<std::size_t> counts(2);
  CHECK_THROWS_WITH_AS(sample(m, 1, out.mutable_view(), counts), doctest::Contains("counts has 2 entries, expected 1"),
                       std::invalid_argument);
  CHECK_THROWS_AS(sample(BinghamMixture(), 10, 1), std::logic_error);
}

// ---- MAP --------------------------------------------------------------------------------------

TEST_CASE("MAP of a two-component mixture with a known dominant mode") {
  std::mt19937_64 rng(8501);
  // alpha = (0.7, 0.3), both K = -100 (1, 1, 1), modes 90 degrees of rotation apart. Near m1 the
  // second component's relative weight is (0.3 / 0.7) e^(-100 sin^2 45 deg) ~ 1e-22, so the mixture
  // mode is m1 to ~1e-22 rad, and log BMM(m1) - log BMM(m2) = log(7/3) > 0: m1 is the MAP.
  const Eigen::Vector4d m1 = test::random_unit(rng);
  const Eigen::Vector4d m2 = (Quaternion::from_wxyz(m1) * Quaternion::from_wxyz(axis_angle({1, 2, 3}, std::numbers::pi / 2))).wxyz();
  const BinghamMixture m({0.7, 0.3}, {Bingham({-100, -100, -100}, basis_with_mode(m1)),
                                      Bingham({-100, -100, -100}, basis_with_mode(m2))});
  MapOptions options;  // 50,000 samples
  options.refine = false;
  const MapEstimate raw = MapEstimator(options).estimate(m, 1234);
  // Without refinement: the best sample is the one of the ~35,000 from component 1 nearest m1.
  // With s = sin(phi), phi its S^3 angle to m1, P(s < r) >= 4 k^1.5 r^3 / (3 sqrt(pi)) (1 - 3/(2k))
  // ~ 740 r^3 for k = 100; P(all 35,000 miss) = exp(-35,000 * 740 r^3) <= 1e-9 at r = 9.3e-3, i.e. a
  // rotation angle 2 phi <= 1.07 degrees.
  CAPTURE(raw.best_sample_log_density);
  CHECK(angle_deg(raw.mode.wxyz(), m1) < 1.1);
  CHECK(raw.refine_iterations == 0);
  CHECK(raw.log_density == doctest::Approx(m.log_density(raw.mode)).epsilon(1e-14));

  options.refine = true;
  const MapEstimate refined = MapEstimator(options).estimate(m, 1234);
  CHECK(refined.converged);
  CHECK(angle_deg(refined.mode.wxyz(), m1) < 1e-6);
  CHECK(refined.log_density >= m.log_density(refined.best_sample));
  CHECK(refined.log_density == doctest::Approx(m.log_density(Quaternion::from_wxyz(m1))).epsilon(1e-14));
  MESSAGE("unrefined error " << angle_deg(raw.mode.wxyz(), m1) << " deg, refined " << angle_deg(refined.mode.wxyz(), m1)
                             << " deg in " << refined.refine_iterations << " iterations");
}

TEST_CASE("MAP between two overlapping equal components is their midpoint (symmetry)") {
  std::mt19937_64 rng(8502);
  // Equal weights and concentrations, modes 10 degrees apart (2 sigma of one component is ~16
  // degrees: the mixture is unimodal). The reflection exchanging the two modes maps the mixture
  // to itself, so its (unique) maximum is on the bisector: the geodesic midpoint.
  const Eigen::Vector4d c = test::random_unit(rng);
  const Quaternion h = Quaternion::from_wxyz(axis_angle({0.3, -1, 0.5}, 5 / kDeg));
  const Eigen::Vector4d m1 = (Quaternion::from_wxyz(c) * h).wxyz(), m2 = (Quaternion::from_wxyz(c) * h.conjugate()).wxyz();
  // Isotropic components: the reflection symmetry holds for any bases.
  const BinghamMixture m({0.5, 0.5}, {Bingham({-100, -100, -100}, basis_with_mode(m1)),
                                      Bingham({-100, -100, -100}, basis_with_mode(m2))});
  const MapEstimate e = MapEstimator().estimate(m, 99);
  CHECK(e.converged);
  CHECK(angle_deg(e.mode.wxyz(), c) < 1e-6);
  CHECK(angle_deg(e.best_sample.wxyz(), c) > angle_deg(e.mode.wxyz(), c));
}

TEST_CASE("refinement never decreases log BMM and stops at a local maximum") {
  std::mt19937_64 rng(8503);
  // The 28 great circles of a view-classification model plus a uniform floor: many ridges and
  // saddles, concave nowhere near most starts.
  std::vector<double> w;
  std::vector<Bingham> comps;
  std::uniform_real_distribution<double> U(0.1, 1);
  for (int i = 0; i < 28; ++i) {
    w.push_back(U(rng));
    comps.emplace_back(Eigen::Vector3d(-120, -27, 0), test::random_basis(rng));
  }
  w.push_back(0.5);
  comps.push_back(Bingham::uniform());
  const BinghamMixture m = BinghamMixture::from_unnormalized(w, comps);
  int converged = 0;
  for (int t = 0; t < 100; ++t) {
    const Quaternion start = Quaternion::from_wxyz(test::random_unit(rng));
    const RefinedMode r = refine_mode(m, start);
    CHECK(r.start_log_density == doctest::Approx(m.log_density(start)).epsilon(1e-13));
    CHECK(r.log_density >= r.start_log_density);
    CHECK(r.log_density == doctest::Approx(m.log_density(r.mode)).epsilon(1e-14));
    if (!r.converged) continue;
    ++converged;
    // A local maximum on S^3: zero first and non-positive second differences along the tangent
    // directions (central differences with h = 1e-4 rad: O(h^2) truncation, rounding 1e-16 / h^2).
    const Quaternion q = r.mode;
    const double f0 = m.log_density(q);
    for (const Quaternion& e : {Quaternion(0, 1, 0, 0), Quaternion(0, 0, 1, 0), Quaternion(0, 0, 0, 1)}) {
      const Eigen::Vector4d dir = (q * e).wxyz();
      const double h = 1e-4;
      const double fp = m.log_density(Eigen::Vector4d((std::cos(h) * q.wxyz() + std::sin(h) * dir)));
      const double fm = m.log_density(Eigen::Vector4d((std::cos(h) * q.wxyz() - std::sin(h) * dir)));
      CHECK(std::abs(fp - fm) / (2 * h) < 1e-5);
      CHECK((fp + fm - 2 * f0) / (h * h) < 1e-3);
    }
  }
  MESSAGE(converged << " of 100 refinements converged");
  CHECK(converged >= 95);
}

TEST_CASE("MAP is the same on 1 and 2 threads and reuses its buffers") {
  std::mt19937_64 rng(8601);
  const BinghamMixture m = three_components(rng);
  MapOptions options;
  options.samples = 20000;
  MapEstimator one(options), two(options);
  MapEstimate a, b;
  tbb::task_arena(1).execute([&] { a = one.estimate(m, 7); });
  tbb::task_arena(2).execute([&] { b = two.estimate(m, 7); });
  CHECK(a.mode == b.mode);
  CHECK(a.best_sample == b.best_sample);
  CHECK(a.log_density == b.log_density);
  CHECK(same_bits(one.samples(), two.samples()));
  // Same sample count: the buffers stay where they are.
  const double* w = one.samples().w.data();
  const double* l = one.log_densities().data();
  one.estimate(m, 8);
  one.estimate(multiply(m, m), 9);
  CHECK(one.samples().w.data() == w);
  CHECK(one.log_densities().data() == l);
  // The best sample is the arg-max of the stored log-densities.
  const MapEstimate latest = one.estimate(m, 10);
  const auto ld = one.log_densities();
  CHECK(latest.best_sample_log_density == *std::max_element(ld.begin(), ld.end()));

  MapOptions bad;
  bad.samples = 0;
  CHECK_THROWS_WITH_AS(MapEstimator{bad}, doctest::Contains("MapOptions.samples"), std::invalid_argument);
  bad = {};
  bad.refinement.step_tolerance = 0;
  CHECK_THROWS_WITH_AS(MapEstimator{bad}, doctest::Contains("step_tolerance"), std::invalid_argument);
  CHECK_THROWS_AS(refine_mode(m, Quaternion(0, 0, 0, 0)), std::invalid_argument);
  CHECK_THROWS_AS(MapEstimator().estimate(BinghamMixture(), 1), std::logic_error);
}

TEST_CASE("product mixture: 1 and 2 threads give the same components and weights") {
  if (bmm::test::allowed_threads() < 2) BMM_SKIP("this process may use only 1 thread: 2 threads would run as 1");
  std::mt19937_64 rng(8701);
  const BinghamMixture a = three_components(rng), b = three_components(rng);
  BinghamMixture p1, p2;
  tbb::task_arena(1).execute([&] { p1 = multiply(a, b); });
  tbb::task_arena(2).execute([&] { p2 = multiply(a, b); });
  REQUIRE(p1.size() == p2.size());
  for (std::size_t k = 0; k < p1.size(); ++k) {
    CHECK(p1.weight(k) == p2.weight(k));
    CHECK(p1.component(k).kappa() == p2.component(k).kappa());
    CHECK(p1.component(k).basis() == p2.component(k).basis());
  }
}

TEST_CASE("MixtureMultiplier gives multiply()'s result into a reused mixture and rejects aliasing") {
  std::mt19937_64 rng(8702);
  const BinghamMixture a = three_components(rng), b = three_components(rng);
  MixtureMultiplier multiplier;
  BinghamMixture out;
  for (int repeat = 0; repeat < 2; ++repeat) {  // the second product reuses the buffers
    multiplier.multiply(a, b, out);
    const BinghamMixture expected = multiply(a, b);
    REQUIRE(out.size() == expected.size());
    for (std::size_t k = 0; k < out.size(); ++k) {
      CHECK(out.weight(k) == expected.weight(k));
      CHECK(out.component(k).kappa() == expected.component(k).kappa());
    }
  }
  BinghamMixture self = a;
  CHECK_THROWS_WITH_AS(multiplier.multiply(self, b, self), doctest::Contains("also an input"), std::invalid_argument);
  MixtureProductOptions dropped;
  dropped.weights = MixtureProductWeights::dropped_integral;
  MixtureMultiplier dm(dropped);
  dm.multiply(a, b, out);
  CHECK(out.weight(0) == doctest::Approx(a.weight(0) * b.weight(0)).epsilon(1e-12));
}

TEST_CASE("MAP: float32 ranking finds the same refined mode as float64 ranking") {
  std::mt19937_64 rng(8703);
  for (int trial = 0; trial < 5; ++trial) {
    const BinghamMixture m = three_components(rng);
    MapOptions o32, o64;
    o64.ranking_precision = Precision::float64;
    MapEstimator e32(o32), e64(o64);
    const MapEstimate a = e32.estimate(m, 20 + trial), b = e64.estimate(m, 20 + trial);
    // The same samples (same seed); the float ranking is within its error bound of the double one.
    CHECK(std::abs(a.best_sample_log_density - b.best_sample_log_density) < 1e-3);
    // Both refinements climb to the same maximum.
    CHECK(angular_distance_deg(a.mode, b.mode) < 1e-5);
    CHECK(a.log_density == doctest::Approx(b.log_density).epsilon(1e-12));
  }
}
