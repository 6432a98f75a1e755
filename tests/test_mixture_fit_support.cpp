// Sample consensus: a component must be supported by several distinct samples (min_inliers counts
// effective distinct samples, (sum w)^2 / sum w^2, copies merged). The SMC flaw this guards against:
// after resampling, ~1% of the particles can be copies of one particle near a flipped measurement;
// fitted as a component they give K at the concentration clamp (-1e5), whose peak density wins the
// MAP estimate 90-170 degrees off (tests/test_filters.cpp has the end-to-end run).
//
// Data: a posterior-like component sampled with bmm::sample (exact sampler, seeded), plus exact
// copies of one far rotation. Error bars as tests/test_mixture_fit.cpp: a weight share w of n
// samples has sd sqrt(w (1 - w) / n) (tolerance 4 sd + the consensus' truncation bias 0.003).
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/models/sampling.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

using namespace bmm;

namespace {

using test::axis_angle;
using test::basis_with_mode;

double uniform_weight_of(const BinghamMixture& m) {
  double u = 0;
  for (std::size_t i = 0; i < m.size(); ++i)
    if (m.component(i).kappa().isZero(0.0)) u += m.weight(i);
  return u;
}

/// The Bingham components (K != 0) whose mode is within `deg` degrees of q.
std::vector<std::size_t> components_near(const BinghamMixture& m, const Quaternion& q, double deg) {
  std::vector<std::size_t> found;
  for (std::size_t i = 0; i < m.size(); ++i)
    if (!m.component(i).kappa().isZero(0.0) && angular_distance_deg(m.component(i).mode_quaternion(), q) < deg)
      found.push_back(i);
  return found;
}

const Quaternion kTruth = axis_angle(0.7, 1, -2, 0.5);
const Quaternion kFar = kTruth * axis_angle(std::acos(-1.0) / 2, 0, 0, 1);  // 90 deg off: a flipped view
// The posterior of a few K = -60 measurements: K ~ -300.
const Bingham kPosterior({-320, -300, -280}, basis_with_mode(kTruth));

}  // namespace

TEST_CASE("1% exact copies of one far sample are no component: their weight goes to the uniform one") {
  const std::size_t n = 99000, copies = 1000;  // 1% of 100k, as the SMC runs showed
  const QuaternionArray<double> spread = sample(kPosterior, n, 5);
  // As the resampler leaves them: the copies follow each other.
  QuaternionArray<double> with_copies(n + copies);
  for (std::size_t i = 0; i < n; ++i) with_copies.set(i, spread[i]);
  for (std::size_t i = 0; i < copies; ++i) with_copies.set(n + i, kFar);
  // The same set as distinct samples with multiplicities (what the SMC filter passes).
  QuaternionArray<double> distinct(n + 1);
  std::vector<double> multiplicity(n + 1, 1.0);
  for (std::size_t i = 0; i < n; ++i) distinct.set(i, spread[i]);
  distinct.set(n, kFar);
  multiplicity[n] = static_cast<double>(copies);

  for (const std::uint64_t seed : {1, 2, 3, 4}) {
    CAPTURE(seed);
    SampleConsensusFitter fitter;
    const BinghamMixture a = fitter.fit(with_copies, seed);
    CHECK(fitter.summary().distinct_samples == n + 1);
    // No component at (or near) the copies, none at the concentration clamp.
    CHECK(components_near(a, kFar, 30).empty());
    for (std::size_t i = 0; i < a.size(); ++i) CHECK(a.component(i).kappa().minCoeff() > 0.5 * FitOptions{}.min_kappa);
    // The posterior component is found with its weight (the copies' 1% is in the uniform component).
    const std::vector<std::size_t> main = components_near(a, kTruth, 1.0);
    REQUIRE(main.size() == 1);
    const double w = 0.99;
    CHECK(std::abs(a.weight(main[0]) - w) < 4 * std::sqrt(w * (1 - w) / 1e5) + 0.003);
    CHECK(uniform_weight_of(a) >= 0.01 - 1e-12);
    // The MAP-relevant quantity: the far point's density is far below the mode's.
    CHECK(a.log_density(kFar) < a.log_density(kTruth) - 5);

    // Weighted distinct samples give the very same fit (the copies are merged into exactly that).
    SampleConsensusFitter weighted;
    const BinghamMixture b = weighted.fit(distinct, multiplicity, seed);
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a.weight(i) == b.weight(i));
      CHECK(a.component(i).parameter_matrix() == b.component(i).parameter_matrix());
    }
  }
}

TEST_CASE("a heavy sample among many distinct ones does not cost its component") {
  // 2000 distinct samples, one of them with multiplicity 500: n_eff = 2500^2 / (1999 + 500^2) = 24.8
  // distinct samples, a component (its scatter is the weighted one: more concentrated about that
  // sample, as the resampled set is).
  const QuaternionArray<double> s = sample(kPosterior, 2000, 9);
  std::vector<double> w(2000, 1.0);
  w[777] = 500;
  SampleConsensusFitter fitter;
  const BinghamMixture m = fitter.fit(s, w, 1);
  const std::vector<std::size_t> main = components_near(m, kTruth, 5.0);
  REQUIRE(main.size() == 1);
  CHECK(m.weight(main[0]) > 0.95);
  CHECK(fitter.summary().unsupported == 0);
}

TEST_CASE("an unsupported heavy sample does not stop the search: smaller real components are still found") {
  // Component A 70%, the copies of one far sample 20%, component B 10% (less than the copies'
  // weight, so the greedy may meet the copies first). B must be found; the copies' weight must be
  // in the uniform component.
  const Quaternion b_mode = kTruth * axis_angle(2.0, 1, 0, 0);  // 115 deg from A, ~100 from the copies
  const Bingham kB({-400, -350, -300}, basis_with_mode(b_mode));
  const std::size_t na = 70000, nb = 10000, copies = 20000;
  const QuaternionArray<double> a = sample(kPosterior, na, 21);
  SamplingOptions so;
  so.first_stream = std::uint64_t{1} << 32;
  const QuaternionArray<double> b = sample(kB, nb, 21, so);
  QuaternionArray<double> s(na + 1 + nb);
  std::vector<double> w(na + 1 + nb, 1.0);
  for (std::size_t i = 0; i < na; ++i) s.set(i, a[i]);
  s.set(na, kFar);
  w[na] = static_cast<double>(copies);
  for (std::size_t i = 0; i < nb; ++i) s.set(na + 1 + i, b[i]);
  const double total = static_cast<double>(na + nb + copies);
  for (const std::uint64_t seed : {1, 2, 3}) {
    CAPTURE(seed);
    SampleConsensusFitter fitter;
    const BinghamMixture m = fitter.fit(s, w, seed);
    CHECK(components_near(m, kFar, 30).empty());
    const std::vector<std::size_t> found_a = components_near(m, kTruth, 1.0), found_b = components_near(m, b_mode, 1.0);
    REQUIRE(found_a.size() == 1);
    REQUIRE(found_b.size() == 1);
    const double wa = na / total, wb = nb / total, wu = copies / total;
    CHECK(std::abs(m.weight(found_a[0]) - wa) < 4 * std::sqrt(wa * (1 - wa) / total) + 0.003);
    CHECK(std::abs(m.weight(found_b[0]) - wb) < 4 * std::sqrt(wb * (1 - wb) / total) + 0.003);
    CHECK(uniform_weight_of(m) >= wu - 1e-12);
    CHECK(uniform_weight_of(m) < wu + 0.003);
    CHECK(fitter.summary().unsupported >= 1);
    CHECK(fitter.summary().unsupported_weight >= wu - 1e-12);
  }
}

TEST_CASE("a posterior collapsed onto a few particles keeps its location (no uniform fit)") {
  // A likelihood far narrower than the prior's spread leaves the weight on a handful of particles:
  // after resampling, 3 distinct rotations 0.5 degrees apart with ~33k copies each. No component has
  // min_inliers = 4 distinct samples, but the data say where the object is: the fit must be one
  // concentrated Bingham there, not the uniform distribution (which would restart the filter); only
  // sample consensus' min_weight share stays uniform, so that a wrong collapse can still be left.
  const Quaternion q = Quaternion(0.4, 0.2, -0.6, 0.66).normalized();
  const Quaternion near[3] = {q, (q * axis_angle(0.5 * M_PI / 180, 1, 0, 0)).normalized(),
                              (q * axis_angle(0.5 * M_PI / 180, 0, 1, 0)).normalized()};
  QuaternionArray<double> s(99000);
  for (std::size_t i = 0; i < s.size(); ++i) s.set(i, near[i / 33000]);
  for (const MixtureFitMethod method : {MixtureFitMethod::sample_consensus, MixtureFitMethod::em}) {
    CAPTURE(static_cast<int>(method));
    MixtureFitOptions o;
    o.method = method;
    const BinghamMixture m = make_mixture_fitter(o)->fit(s, 3);
    REQUIRE(m.size() >= 1);
    CHECK(uniform_weight_of(m) <= SampleConsensusOptions{}.min_weight + 1e-12);  // the share kept uniform
    std::size_t heaviest = 0;
    for (std::size_t i = 1; i < m.size(); ++i)
      if (m.weight(i) > m.weight(heaviest)) heaviest = i;
    const Quaternion mode = m.component(heaviest).mode_quaternion();
    CHECK(std::abs(mode.dot(q)) > std::cos(1.0 * M_PI / 360));  // within 1 degree of rotation
    CHECK(m.component(heaviest).kappa()[0] < -1000);            // concentrated, not a broad blob
  }
}

TEST_CASE("the heaviest unsupported candidate stands in with at least a min_weight share left uniform") {
  // The stand-in branch: nothing is supported, but a candidate has >= 4 distinct inliers. Two
  // clusters as a resampler leaves a collapsed posterior: cluster A, one heavy sample (a particle's
  // copies) with 40 distinct neighbours within 0.3 deg (more than `neighborhood`, so a candidate's
  // subset stays in A), n_eff = (W + 40)^2 / (W^2 + 40) ~ 1 < min_inliers = 4; cluster B, one sample
  // and 5 neighbours 90 deg away with weight `b` of the total 20000.
  // b = 50 (below min_weight): B is too light for a round, its samples are leftovers; the stand-in A
  // gets 1 - min_weight of the total, the uniform component min_weight (it had b / total before).
  // b = 600 (above): B is an unsupported round of its own, its inliers join the uniform component,
  // which is exactly their share, A its own (as before; no sample is left, src.total = 0).
  const Quaternion qa = Quaternion(0.3, -0.5, 0.7, 0.4).normalized();
  const Quaternion qb = (qa * axis_angle(M_PI / 2, 0.2, 1, -0.4)).normalized();
  const double min_weight = SampleConsensusOptions{}.min_weight, total = 20000;
  const Quaternion centre[2] = {qa, qb};
  const std::size_t neighbours[2] = {40, 5};
  REQUIRE(angular_distance_deg(qa, qb) == doctest::Approx(90).epsilon(1e-9));
  for (const double b : {50.0, 600.0}) {
    CAPTURE(b);
    QuaternionArray<double> s(2 + neighbours[0] + neighbours[1]);
    std::vector<double> w(s.size(), 1.0);
    std::mt19937_64 rng(23);
    std::size_t k = 0;
    for (std::size_t c = 0; c < 2; ++c) {
      w[k] = (c == 0 ? total - b : b) - static_cast<double>(neighbours[c]);
      s.set(k++, centre[c]);
      for (std::size_t i = 0; i < neighbours[c]; ++i) {
        const Eigen::Vector4d axis = test::random_unit(rng);
        const double angle = (0.05 + 0.25 * static_cast<double>(i) / static_cast<double>(neighbours[c])) * M_PI / 180;
        s.set(k++, (centre[c] * axis_angle(angle, axis[0], axis[1], axis[2])).normalized());
      }
    }
    for (const std::uint64_t seed : {1, 2, 3}) {
      CAPTURE(seed);
      SampleConsensusFitter fitter;
      const BinghamMixture m = fitter.fit(s, w, seed);
      const MixtureFitSummary& summary = fitter.summary();
      REQUIRE(summary.distinct_samples == s.size());
      // One Bingham (the stand-in, at A) + the uniform component.
      REQUIRE(m.size() == 2);
      REQUIRE(summary.components == 1);
      const std::vector<std::size_t> found = components_near(m, qa, 1.0);
      REQUIRE(found.size() == 1);
      CHECK(components_near(m, qb, 30).empty());
      const double leftovers = b / total;
      const double expected_uniform = std::max(leftovers, min_weight);
      CHECK(uniform_weight_of(m) == doctest::Approx(expected_uniform).epsilon(1e-12));
      CHECK(m.weight(found[0]) == doctest::Approx(1 - expected_uniform).epsilon(1e-12));
      CHECK(uniform_weight_of(m) >= min_weight - 1e-15);
      CHECK(summary.uniform_weight == uniform_weight_of(m));
      // B's round (b = 600) is the one rejected candidate; the stand-in is not counted as rejected.
      CHECK(summary.unsupported == (b > min_weight * total ? 1u : 0u));
      CHECK(summary.unsupported_weight == doctest::Approx(b > min_weight * total ? leftovers : 0.0).epsilon(1e-12));
    }
  }
}
