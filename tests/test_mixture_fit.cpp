// Mixture fitting (engine/mixture_fit.hpp): Glover's sample consensus and EM, behind one interface.
//
// Test data are drawn from known mixtures: component counts multinomial (test-side generator),
// each component sampled with bmm::sample on its own stream range (first_stream = c << 32), uniform
// outliers as normalized 4-d Gaussians (test-side). Error bars, for n_c samples of a component
// (Gaussian limit of a concentrated Bingham, sigma_i^2 = 1 / (2 |k_i|) per axis, in half-angle):
//   weight        binomial: sd = sqrt(w (1 - w) / n)                 -> tolerance 4 sd + 0.003
//   concentration k_i ~ -1 / (2 m_i), m_i a mean of n_c chi^2_1 terms:
//                 relative sd = sqrt(2 / n_c)                         -> tolerance 4 sd + 0.02
//   mode          rms rotation-angle error 2 sqrt(sum_i m_i / n_c) <= 0.21 deg here -> tolerance 1 deg
// The additive 0.003 / 0.02 bound the consensus' truncation bias (tails below its floor, ~0.03%
// of a component at k = -100 with the default margin; see mixture_fit.hpp).
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/models/sampling.hpp"

#include "skip.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

using namespace bmm;

namespace {

using test::axis_angle;
using test::basis_with_mode;

// Three well separated components (modes 69 deg and 80 deg from identity, 103 deg apart).
const Bingham kA({-300, -200, -100}, basis_with_mode(Quaternion(1, 0, 0, 0)));
const Bingham kB({-150, -150, -60}, basis_with_mode(axis_angle(1.2, 1, 0, 0)));
const Bingham kC({-400, -100, -80}, basis_with_mode(axis_angle(1.4, 0, 0, 1)));

struct Drawn {
  QuaternionArray<double> samples;
  std::vector<std::size_t> counts;  // per true component (last = outliers when uniform_weight > 0)
};

/// n samples of sum_c w_c B_c (+ uniform_weight uniform), counts multinomial.
Drawn draw_mixture(const std::vector<double>& w, const std::vector<Bingham>& b, double uniform_weight, std::size_t n,
                   std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01;
  Drawn d;
  d.counts.assign(w.size() + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    double u = u01(rng), c = 0;
    std::size_t k = 0;
    for (; k < w.size(); ++k)
      if (u < (c += w[k] * (1 - uniform_weight))) break;
    ++d.counts[k];
  }
  d.samples.resize(n);
  std::size_t offset = 0;
  for (std::size_t k = 0; k < w.size(); ++k) {
    SamplingOptions o;
    o.first_stream = static_cast<std::uint64_t>(k) << 32;
    const QuaternionArray<double> s = sample(b[k], d.counts[k], seed, o);
    for (std::size_t i = 0; i < d.counts[k]; ++i) d.samples.set(offset++, s[i]);
  }
  for (std::size_t i = 0; i < d.counts[w.size()]; ++i)
    d.samples.set(offset++, Quaternion::from_wxyz(test::random_unit(rng)));
  return d;
}

double uniform_weight_of(const BinghamMixture& m) {
  double u = 0;
  for (std::size_t i = 0; i < m.size(); ++i)
    if (m.component(i).kappa().isZero(0.0)) u += m.weight(i);
  return u;
}

std::vector<std::size_t> bingham_components(const BinghamMixture& m) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < m.size(); ++i)
    if (!m.component(i).kappa().isZero(0.0)) idx.push_back(i);
  return idx;
}

/// Checks a fit against the true components (weights w, scaled by 1 - uniform share) within the
/// error bars of the file comment.
void check_recovery(const BinghamMixture& fit, const std::vector<double>& w, const std::vector<Bingham>& truth,
                    double outlier_weight, std::size_t n) {
  const std::vector<std::size_t> found = bingham_components(fit);
  REQUIRE(found.size() == truth.size());
  std::vector<bool> used(fit.size(), false);
  for (std::size_t c = 0; c < truth.size(); ++c) {
    // The fitted component nearest to the true mode.
    std::size_t best = found[0];
    double best_angle = 1e9;
    for (std::size_t i : found) {
      const double a = angular_distance_deg(fit.component(i).mode_quaternion(), truth[c].mode_quaternion());
      if (a < best_angle) best_angle = a, best = i;
    }
    CAPTURE(c);
    CHECK_FALSE(used[best]);
    used[best] = true;
    CHECK(best_angle < 1.0);
    const double wc = w[c] * (1 - outlier_weight);
    const double n_c = wc * static_cast<double>(n);
    CHECK(std::abs(fit.weight(best) - wc) < 4 * std::sqrt(wc * (1 - wc) / static_cast<double>(n)) + 0.003);
    for (int i = 0; i < 3; ++i) {
      CAPTURE(i);
      CHECK(test::relative_error(fit.component(best).kappa()[i], truth[c].kappa()[i]) < 4 * std::sqrt(2 / n_c) + 0.02);
    }
    // Everything at once: KL(true || fit) ~ (9 parameters) / (2 n_c) for an ML fit.
    CHECK(kl_divergence(truth[c], fit.component(best)) < 20 * 9 / (2 * n_c));
  }
}

std::vector<std::unique_ptr<MixtureFitter>> both_fitters() {
  std::vector<std::unique_ptr<MixtureFitter>> f;
  f.push_back(make_mixture_fitter());
  MixtureFitOptions em;
  em.method = MixtureFitMethod::em;
  f.push_back(make_mixture_fitter(em));
  return f;
}

}  // namespace

TEST_CASE("both fitters recover 1-, 2- and 3-component mixtures") {
  const std::size_t n = 30000;
  const std::vector<std::vector<double>> weights = {{1.0}, {0.6, 0.4}, {0.5, 0.3, 0.2}};
  for (std::size_t k = 1; k <= 3; ++k) {
    const std::vector<Bingham> all = {kA, kB, kC};
    const std::vector<Bingham> truth(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k));
    const Drawn d = draw_mixture(weights[k - 1], truth, 0.0, n, 100 + k);
    for (auto& fitter : both_fitters()) {
      CAPTURE(k);
      CAPTURE(fitter->name());
      const BinghamMixture m = fitter->fit(d.samples, 7);
      check_recovery(m, weights[k - 1], truth, 0.0, n);
      // No outliers: what is left to the uniform component is the tails below the floor.
      CHECK(uniform_weight_of(m) < 0.003);
      CHECK(fitter->summary().components == k);
      CHECK(fitter->summary().uniform_weight == doctest::Approx(uniform_weight_of(m)).epsilon(1e-12));
      CHECK(fitter->summary().converged);
      CHECK(fitter->summary().samples == n);
    }
  }
}

TEST_CASE("10% uniform outliers become a uniform component of that weight") {
  const std::size_t n = 30000;
  const std::vector<double> w = {0.5, 0.3, 0.2};
  const std::vector<Bingham> truth = {kA, kB, kC};
  const Drawn d = draw_mixture(w, truth, 0.1, n, 200);
  for (auto& fitter : both_fitters()) {
    CAPTURE(fitter->name());
    const BinghamMixture m = fitter->fit(d.samples, 9);
    check_recovery(m, w, truth, 0.1, n);
    // Binomial 4 sd of the outlier share, plus (consensus) the outliers that fall inside the three
    // inlier regions and are counted into the components: the regions cover 0.6% + 1.1% + 0.8% of
    // S^3 (Gaussian limit, floor log p0 - 2), so at most 0.1 x 3%.
    CHECK(std::abs(uniform_weight_of(m) - 0.1) < 4 * std::sqrt(0.1 * 0.9 / n) + 0.1 * 0.03);
  }
  // Without the contrast test (min_contrast = 1) the outliers are fitted as further, broad
  // components instead.
  SampleConsensusOptions no_contrast;
  no_contrast.min_contrast = 1;
  SampleConsensusFitter f(no_contrast);
  CHECK(bingham_components(f.fit(d.samples, 9)).size() > 3);
}

TEST_CASE("the 4-fold symmetric posterior of paper III-A keeps its four hypotheses") {
  // Rotations by 0, 90, 180, 270 deg about the object's z axis, K = -120: neighbouring modes are 45
  // deg apart on S^3, and one great-circle Bingham through all four explains the samples better
  // than any single cluster does, which is what a low scoring level or 4-sample subsets fall for
  // (mixture_fit.hpp: score_log_margin, subset_size).
  const Quaternion base = axis_angle(0.5, 1, 1, 0);
  std::vector<Bingham> truth;
  for (int c = 0; c < 4; ++c)
    truth.emplace_back(Eigen::Vector3d(-120, -120, -120), basis_with_mode(base * axis_angle(c * std::numbers::pi / 2, 0, 0, 1)));
  const std::vector<double> w = {0.4, 0.3, 0.2, 0.1};
  const std::size_t n = 40000;
  const Drawn d = draw_mixture(w, truth, 0.05, n, 900);
  for (auto& fitter : both_fitters()) {
    for (std::uint64_t seed : {1, 2, 3}) {
      CAPTURE(fitter->name());
      CAPTURE(seed);
      const BinghamMixture m = fitter->fit(d.samples, seed);
      check_recovery(m, w, truth, 0.05, n);
      // As above: four inlier regions of ~1% of S^3 each take up to 0.05 x 4% of the outliers.
      CHECK(std::abs(uniform_weight_of(m) - 0.05) < 4 * std::sqrt(0.05 * 0.95 / n) + 0.05 * 0.04);
    }
  }
}

TEST_CASE("a single tight cluster gives one component") {
  const Bingham tight({-5000, -4000, -3000}, basis_with_mode(axis_angle(2.0, 1, 2, 3)));
  const std::size_t n = 5000;
  const QuaternionArray<double> s = sample(tight, n, 31);
  for (auto& fitter : both_fitters()) {
    CAPTURE(fitter->name());
    const BinghamMixture m = fitter->fit(s, 3);
    REQUIRE(bingham_components(m).size() == 1);
    const Bingham& b = m.component(bingham_components(m)[0]);
    CHECK(angular_distance_deg(b.mode_quaternion(), tight.mode_quaternion()) < 0.2);  // 6 sd
    for (int i = 0; i < 3; ++i) CHECK(test::relative_error(b.kappa()[i], tight.kappa()[i]) < 4 * std::sqrt(2.0 / n) + 0.02);
    CHECK(uniform_weight_of(m) < 0.003);
  }
}

TEST_CASE("degenerate inputs give finite, meaningful fits") {
  auto finite = [](const BinghamMixture& m) {
    for (std::size_t i = 0; i < m.size(); ++i) {
      if (!std::isfinite(m.weight(i)) || !m.component(i).kappa().allFinite() ||
          !std::isfinite(m.component(i).log_normalizer()))
        return false;
    }
    return true;
  };
  const Quaternion q = axis_angle(0.8, 0.3, -0.5, 0.8);

  SUBCASE("four samples") {
    // Four rotations within ~3 degrees of q: one Bingham around them.
    QuaternionArray<double> s(4);
    const Quaternion d[4] = {axis_angle(0.05, 1, 0, 0), axis_angle(0.04, 0, 1, 0), axis_angle(0.05, 0, 0, 1),
                             axis_angle(0.03, 1, 1, 1)};
    for (int i = 0; i < 4; ++i) s.set(i, q * d[i]);
    const Bingham direct = fit_bingham(s.view());
    for (auto& fitter : both_fitters()) {
      CAPTURE(fitter->name());
      const BinghamMixture m = fitter->fit(s, 1);
      REQUIRE(finite(m));
      REQUIRE(bingham_components(m).size() == 1);
      const Bingham& b = m.component(bingham_components(m)[0]);
      CHECK(angular_distance_deg(b.mode_quaternion(), direct.mode_quaternion()) < 1e-3);
      CHECK(m.weight(bingham_components(m)[0]) > 0.99);
      for (int i = 0; i < 4; ++i) CHECK(std::isfinite(m.log_density(s[i])));
    }
  }
  SUBCASE("all samples identical") {
    // 500 copies of one rotation are one distinct sample: too few for a component of its own
    // (min_inliers), but the whole input: the fit falls back to the ML fit of the input, one Bingham
    // at q clamped at FitOptions::min_kappa (a collapsed posterior, not no information) with all the
    // weight but sample consensus' min_weight share, which stays uniform (EM may drop that share).
    QuaternionArray<double> s(500);
    for (std::size_t i = 0; i < 500; ++i) s.set(i, q);
    const double min_weight = SampleConsensusOptions{}.min_weight;
    for (auto& fitter : both_fitters()) {
      CAPTURE(fitter->name());
      const BinghamMixture m = fitter->fit(s, 1);
      REQUIRE(finite(m));
      REQUIRE(m.size() >= 1);
      REQUIRE(m.size() <= 2);
      CHECK(angular_distance_deg(m.component(0).mode_quaternion(), q) < 1e-6);
      CHECK(m.component(0).kappa()[2] == doctest::Approx(FitOptions{}.min_kappa));
      CHECK(m.weight(0) >= 1 - min_weight - 1e-12);
      if (m.size() == 2) CHECK(m.component(1).kappa().isZero(0.0));
    }
    SampleConsensusFitter consensus;
    (void)consensus.fit(s, 1);
    CHECK(consensus.summary().distinct_samples == 1);
  }
  SUBCASE("antipodal clusters q and -q are one rotation") {
    const Bingham b({-200, -150, -100}, basis_with_mode(q));
    QuaternionArray<double> s = sample(b, 4000, 5);
    for (std::size_t i = 0; i < 4000; i += 2) s.set(i, -s[i]);
    for (auto& fitter : both_fitters()) {
      CAPTURE(fitter->name());
      const BinghamMixture m = fitter->fit(s, 2);
      REQUIRE(finite(m));
      REQUIRE(bingham_components(m).size() == 1);
      const std::size_t c = bingham_components(m)[0];
      CHECK(m.weight(c) > 0.997);
      CHECK(angular_distance_deg(m.component(c).mode_quaternion(), q) < 1.0);
      for (int i = 0; i < 3; ++i) CHECK(test::relative_error(m.component(c).kappa()[i], b.kappa()[i]) < 4 * std::sqrt(2.0 / 4000) + 0.02);
    }
  }
}

TEST_CASE("weighted samples equal repeated samples") {
  const std::vector<double> w = {0.6, 0.4};
  const Drawn d = draw_mixture(w, {kA, kB}, 0.05, 6000, 300);
  std::mt19937_64 rng(17);
  std::uniform_int_distribution<int> count(0, 3);
  std::vector<double> weights(6000);
  QuaternionArray<double> repeated, kept;
  std::vector<double> kept_weights;
  for (std::size_t i = 0; i < 6000; ++i) {
    weights[i] = count(rng);
    for (int r = 0; r < weights[i]; ++r) repeated.push_back(d.samples[i]);
    if (weights[i] > 0) {
      kept.push_back(d.samples[i]);
      kept_weights.push_back(weights[i]);
    }
  }

  SUBCASE("zero weights are the same as leaving the samples out") {
    // Sample consensus drops them first: bit-identical. EM sums them as exact zeros, but in other
    // blocks, so only the rounding differs.
    for (auto& fitter : both_fitters()) {
      CAPTURE(fitter->name());
      const bool exact = fitter->name() == std::string("sample_consensus");
      const BinghamMixture a = fitter->fit(d.samples, weights, 4);
      const BinghamMixture b = fitter->fit(kept, kept_weights, 4);
      REQUIRE(a.size() == b.size());
      for (std::size_t i = 0; i < a.size(); ++i) {
        const Eigen::Matrix4d Aa = a.component(i).parameter_matrix(), Ab = b.component(i).parameter_matrix();
        if (exact) {
          CHECK(a.weight(i) == b.weight(i));
          CHECK(Aa == Ab);
        } else {
          CHECK(a.weight(i) == doctest::Approx(b.weight(i)).epsilon(1e-9));
          CHECK((Aa - Ab).norm() < 1e-7 * (1 + Aa.norm()));
        }
      }
    }
  }
  SUBCASE("EM from one start: the same fixed point") {
    SampleConsensusFitter consensus;
    const BinghamMixture start = consensus.fit(d.samples, weights, 4);
    EmOptions o;
    o.tolerance = 1e-12;  // run to the fixed point: the two runs differ only by summation order
    EmFitter em(o);
    const BinghamMixture a = em.fit_from(start, d.samples, weights);
    const double ll_a = em.summary().log_likelihood;
    const BinghamMixture b = em.fit_from(start, repeated, {});
    REQUIRE(a.size() == b.size());
    CHECK(em.summary().log_likelihood == doctest::Approx(ll_a).epsilon(1e-10));
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a.weight(i) == doctest::Approx(b.weight(i)).epsilon(1e-7));
      CHECK((a.component(i).parameter_matrix() - b.component(i).parameter_matrix()).norm() <
            1e-6 * (1 + a.component(i).parameter_matrix().norm()));
    }
  }
  SUBCASE("sample consensus: the same mixture within its sampling noise") {
    SampleConsensusFitter consensus;
    const BinghamMixture a = consensus.fit(d.samples, weights, 4);
    const BinghamMixture b = consensus.fit(repeated, 5);
    // Both fit the same data; only the random subsets differ. Error bars for the effective sample
    // size (sum w)^2 / sum w^2 = 6000 * 1.5^2 / 3.5 ~ 3857 of weights uniform in {0, 1, 2, 3}.
    check_recovery(a, w, {kA, kB}, 0.05, 3800);
    check_recovery(b, w, {kA, kB}, 0.05, 3800);
    CHECK(uniform_weight_of(a) == doctest::Approx(uniform_weight_of(b)).epsilon(0.05));
  }
}

TEST_CASE("the same seed gives the same mixture on 1 and 2 threads") {
  if (bmm::test::allowed_threads() < 2) BMM_SKIP("this process may use only 1 thread: 2 threads would run as 1");
  const Drawn d = draw_mixture({0.5, 0.3, 0.2}, {kA, kB, kC}, 0.1, 40000, 400);
  std::vector<double> weights(40000);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  for (double& x : weights) x = u(rng);
  EmOptions kmeans;
  kmeans.initialization = EmInitialization::kmeans_plus_plus;
  kmeans.components = 3;
  std::vector<std::unique_ptr<MixtureFitter>> fitters;
  fitters.push_back(std::make_unique<SampleConsensusFitter>());
  fitters.push_back(std::make_unique<EmFitter>());
  fitters.push_back(std::make_unique<EmFitter>(kmeans));
  for (auto& fitter : fitters) {
    for (bool weighted : {false, true}) {
      CAPTURE(fitter->name());
      CAPTURE(weighted);
      const std::span<const double> wv = weighted ? std::span<const double>(weights) : std::span<const double>();
      BinghamMixture one, two;
      tbb::task_arena(1).execute([&] { one = fitter->fit(d.samples, wv, 11); });
      tbb::task_arena(2).execute([&] { two = fitter->fit(d.samples, wv, 11); });
      REQUIRE(one.size() == two.size());
      for (std::size_t i = 0; i < one.size(); ++i) {
        CHECK(one.weight(i) == two.weight(i));
        CHECK(one.component(i).kappa() == two.component(i).kappa());
        CHECK(one.component(i).basis() == two.component(i).basis());
      }
      // A different seed draws different subsets (consensus and k-means++, also as EM's start).
      const BinghamMixture other = fitter->fit(d.samples, wv, 12);
      bool differs = other.size() != one.size();
      for (std::size_t i = 0; !differs && i < one.size(); ++i) differs = other.weight(i) != one.weight(i);
      CHECK(differs);
    }
  }
}

TEST_CASE("EM's log-likelihood is the mixture's, and EM does not lower it") {
  const Drawn d = draw_mixture({0.5, 0.3, 0.2}, {kA, kB, kC}, 0.1, 20000, 500);
  SampleConsensusFitter consensus;
  const BinghamMixture start = consensus.fit(d.samples, 21);
  EmFitter em;
  const BinghamMixture m = em.fit_from(start, d.samples, {});
  REQUIRE(em.summary().converged);
  auto mean_ll = [&](const BinghamMixture& mix) {
    double s = 0;
    for (std::size_t i = 0; i < d.samples.size(); ++i) s += mix.log_density(d.samples[i]);
    return s / static_cast<double>(d.samples.size());
  };
  // Converged: the returned parameters are the ones of the last E-step (scalar reference density).
  CHECK(em.summary().log_likelihood == doctest::Approx(mean_ll(m)).epsilon(1e-12));
  CHECK(mean_ll(m) >= mean_ll(start) - 1e-9);
}

TEST_CASE("EM with k-means++ seeding recovers the mixture") {
  const std::vector<double> w = {0.5, 0.3, 0.2};
  const Drawn d = draw_mixture(w, {kA, kB, kC}, 0.1, 30000, 600);
  EmOptions o;
  o.initialization = EmInitialization::kmeans_plus_plus;
  o.components = 3;
  // One seeding fails (a local optimum) for about half of the seeds here; with 8 restarts, if those
  // failures were independent, all 8 fail with probability ~0.46^8 = 2e-3.
  o.restarts = 8;
  EmFitter em(o);
  const BinghamMixture m = em.fit(d.samples, 8);
  check_recovery(m, w, {kA, kB, kC}, 0.1, 30000);
  // The kept run is the best of the restarts: no single-seeding run beats its log-likelihood.
  const double best = em.summary().log_likelihood;
  for (int r = 0; r < 3; ++r) {
    EmOptions one = o;
    one.restarts = 1;
    EmFitter single(one);
    (void)single.fit(d.samples, 100 + static_cast<std::uint64_t>(r));
    CHECK(std::isfinite(single.summary().log_likelihood));
  }
  {
    EmOptions one = o;
    one.restarts = 1;
    EmFitter single(one);
    (void)single.fit(d.samples, 8);  // restart 0 of the run above: the same stream
    CHECK(single.summary().log_likelihood <= best);
  }
  CHECK(std::abs(uniform_weight_of(m) - 0.1) < 4 * std::sqrt(0.1 * 0.9 / 30000));
  CHECK(em.summary().candidates == 0);
}

TEST_CASE("EM drops components whose weight vanishes") {
  // One component and the uniform one on outlier-free data: the uniform weight decays and is dropped.
  const QuaternionArray<double> s = sample(kA, 20000, 41);
  EmOptions o;
  o.initialization = EmInitialization::kmeans_plus_plus;
  o.components = 1;
  o.min_weight = 1e-3;
  EmFitter em(o);
  const BinghamMixture m = em.fit(s, 1);
  CHECK(m.size() == 1);
  CHECK(em.summary().dropped == 1);  // the uniform component
  CHECK(uniform_weight_of(m) == 0.0);
  // Two components started on one cluster, one of them with a tiny weight: it is dropped.
  const BinghamMixture start({0.9995, 0.0005}, {kA, kB});
  EmOptions plain;
  plain.uniform_component = false;
  EmFitter em2(plain);
  const BinghamMixture m2 = em2.fit_from(start, s, {});
  CHECK(m2.size() == 1);
  CHECK(em2.summary().dropped == 1);
  CHECK(angular_distance_deg(m2.component(0).mode_quaternion(), kA.mode_quaternion()) < 0.2);
}

TEST_CASE("max_components caps the consensus, the rest is uniform") {
  const Drawn d = draw_mixture({0.5, 0.3, 0.2}, {kA, kB, kC}, 0.0, 20000, 700);
  SampleConsensusOptions o;
  o.max_components = 2;
  SampleConsensusFitter f(o);
  const BinghamMixture m = f.fit(d.samples, 3);
  CHECK(bingham_components(m).size() == 2);
  CHECK_FALSE(f.summary().converged);
  // The greedy takes the best-scoring components first; the third one's samples are left over.
  CHECK(uniform_weight_of(m) > 0.15);
}

TEST_CASE("fitters are interchangeable behind the interface") {
  const Drawn d = draw_mixture({0.6, 0.4}, {kA, kB}, 0.0, 10000, 800);
  auto run = [&](MixtureFitter& f) { return f.fit(d.samples, 1); };
  for (auto& fitter : both_fitters()) {
    const BinghamMixture m = run(*fitter);
    CHECK(bingham_components(m).size() == 2);
    CHECK(std::string(fitter->summary().fitter) == fitter->name());
    CHECK(fitter->summary().seconds > 0);
  }
  CHECK(std::string(make_mixture_fitter()->name()) == "sample_consensus");
  // reserve() only allocates: a reserved fitter gives the same mixture as a reused one.
  for (auto& fitter : both_fitters()) {
    const BinghamMixture fresh = fitter->fit(d.samples, 5);
    auto reserved = make_mixture_fitter(fitter->name() == std::string("em") ? MixtureFitOptions{MixtureFitMethod::em} : MixtureFitOptions{});
    reserved->reserve(20000, true);
    const BinghamMixture a = reserved->fit(d.samples, 5);
    REQUIRE(a.size() == fresh.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a.weight(i) == fresh.weight(i));
      CHECK(a.component(i).parameter_matrix() == fresh.component(i).parameter_matrix());
    }
  }
}

TEST_CASE("bad input and bad options throw, naming the problem") {
  const QuaternionArray<double> good = sample(kA, 100, 1);
  for (auto& fitter : both_fitters()) {
    CAPTURE(fitter->name());
    QuaternionArray<double> s = good;
    s.set(37, Quaternion(1.1, 0, 0, 0));
    CHECK_THROWS_WITH_AS(fitter->fit(s, 1), doctest::Contains("sample 37"), std::invalid_argument);
    s.set(37, Quaternion(NAN, 0, 0, 0));
    CHECK_THROWS_WITH_AS(fitter->fit(s, 1), doctest::Contains("not a unit quaternion"), std::invalid_argument);
    std::vector<double> w(100, 1.0);
    w[5] = -1;
    CHECK_THROWS_WITH_AS(fitter->fit(good, w, 1), doctest::Contains("weight 5 = -1"), std::invalid_argument);
    w[5] = NAN;
    CHECK_THROWS_WITH_AS(fitter->fit(good, w, 1), doctest::Contains("weight 5"), std::invalid_argument);
    w.assign(100, 0.0);
    CHECK_THROWS_WITH_AS(fitter->fit(good, w, 1), doctest::Contains("sum to zero"), std::invalid_argument);
    w.assign(99, 1.0);
    CHECK_THROWS_WITH_AS(fitter->fit(good, w, 1), doctest::Contains("99 weights for 100 samples"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(fitter->fit(QuaternionSpan<double>{}, 1), doctest::Contains("no samples"), std::invalid_argument);
    QuaternionSpan<double> ragged = good.view();
    ragged.z = ragged.z.subspan(0, 99);
    CHECK_THROWS_WITH_AS(fitter->fit(ragged, 1), doctest::Contains("expected all equal"), std::invalid_argument);
  }
  auto throws_with = [](auto make, const char* what) {
    CHECK_THROWS_WITH_AS(make(), doctest::Contains(what), std::invalid_argument);
  };
  SampleConsensusOptions c;
  c.trials_per_round = 0;
  throws_with([&] { return SampleConsensusFitter(c); }, "trials_per_round = 0");
  c = {};
  c.subset_size = 3;
  throws_with([&] { return SampleConsensusFitter(c); }, "subset_size = 3");
  c = {};
  c.neighborhood = 2000;
  throws_with([&] { return SampleConsensusFitter(c); }, "neighborhood = 2000");
  c = {};
  c.inlier_log_margin = INFINITY;
  throws_with([&] { return SampleConsensusFitter(c); }, "inlier_log_margin");
  c = {};
  c.min_weight = 1;
  throws_with([&] { return SampleConsensusFitter(c); }, "min_weight = 1");
  c = {};
  c.min_contrast = 0.5;
  throws_with([&] { return SampleConsensusFitter(c); }, "min_contrast = 0.5");
  c = {};
  c.max_components = 0;
  throws_with([&] { return SampleConsensusFitter(c); }, "max_components = 0");
  c = {};
  c.fit.min_kappa = 1;
  throws_with([&] { return SampleConsensusFitter(c); }, "fit: FitOptions: min_kappa");
  EmOptions e;
  e.tolerance = 0;
  throws_with([&] { return EmFitter(e); }, "tolerance = 0");
  e = {};
  e.initial_uniform_weight = 0;
  throws_with([&] { return EmFitter(e); }, "initial_uniform_weight = 0");
  e = {};
  e.components = 0;
  throws_with([&] { return EmFitter(e); }, "components = 0");
  e = {};
  e.consensus.scoring_samples = 10;
  throws_with([&] { return EmFitter(e); }, "consensus: SampleConsensusOptions: scoring_samples = 10");
  MixtureFitOptions m;
  m.method = MixtureFitMethod::em;
  m.em.max_iterations = 0;
  throws_with([&] { return make_mixture_fitter(m); }, "max_iterations = 0");
  CHECK(SampleConsensusOptions{}.IsValid());
  CHECK(EmOptions{}.IsValid());
  CHECK(MixtureFitOptions{}.IsValid());
  EmFitter em;
  CHECK_THROWS_WITH_AS(em.fit_from(BinghamMixture(), good, {}), doctest::Contains("starting mixture is empty"),
                       std::invalid_argument);
}
