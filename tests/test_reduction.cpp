// Mixture reduction: Runnalls' merge cost against the KL divergences computed directly and the
// bound of eq. 14 against KL divergences integrated numerically over S^3; the greedy order against a
// brute-force search; invariants (size, weights, unchanged small mixtures, identical components);
// the paper's Fig. 2 setting (4-fold symmetric, two components per fold); pruning; determinism.
#include "bmm/engine/filters.hpp"
#include "bmm/engine/reduction.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/mixture_product.hpp"
#include "bmm/models/mixture_sampling.hpp"
#include "bmm/experiments/synthetic.hpp"

#include "skip.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <vector>

using namespace bmm;

namespace {

using bmm::test::basis_with_mode;  // mode last (test_support.hpp)

Quaternion axis_angle(const Eigen::Vector3d& axis, double degrees) {
  const double h = 0.5 * degrees * std::numbers::pi / 180.0;
  const Eigen::Vector3d a = axis.normalized() * std::sin(h);
  return {std::cos(h), a.x(), a.y(), a.z()};
}

Bingham random_bingham(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> k(lo, hi);
  return Bingham(Eigen::Vector3d(k(rng), k(rng), k(rng)), test::random_basis(rng));
}

BinghamMixture random_mixture(std::size_t n, std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> w(0.1, 1.0);
  std::vector<double> weights(n);
  std::vector<Bingham> components;
  for (std::size_t i = 0; i < n; ++i) {
    weights[i] = w(rng);
    components.push_back(random_bingham(rng, lo, hi));
  }
  return BinghamMixture::from_unnormalized(std::move(weights), std::move(components));
}

double max_abs_diff(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) { return (a - b).cwiseAbs().maxCoeff(); }

/// KL(p || q) between two mixtures, integrated numerically over S^3 (independent of the library's
/// closed forms). Smooth integrands only: concentrations of a few tens at most.
double kl_numeric(const BinghamMixture& p, const BinghamMixture& q) {
  return test::integrate_sphere([&](const Eigen::Vector4d& x) {
    const double lp = p.log_density(x);
    return std::exp(lp) * (lp - q.log_density(x));
  });
}

void check_same_mixture(const BinghamMixture& a, const BinghamMixture& b, double tol) {
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a.weight(i) == doctest::Approx(b.weight(i)).epsilon(tol));
    CHECK(max_abs_diff(a.component(i).parameter_matrix(), b.component(i).parameter_matrix()) <=
          tol * (1 + a.component(i).kappa().cwiseAbs().maxCoeff()));
  }
}

}  // namespace

TEST_CASE("merge cost is w_i KL(B_i || B_ij) + w_j KL(B_j || B_ij) and the entropy difference") {
  std::mt19937_64 rng(2718);
  std::vector<Bingham> pool;
  for (int i = 0; i < 12; ++i) pool.push_back(random_bingham(rng, -900, -27));
  for (int i = 0; i < 4; ++i) pool.push_back(random_bingham(rng, -20, 0));
  pool.push_back(Bingham::uniform());
  pool.push_back(Bingham(Eigen::Vector3d(-80, -80, 0), test::random_basis(rng)));  // great circle
  pool.push_back(Bingham(Eigen::Vector3d(-3e5, -2e5, -1e5), test::random_basis(rng)));  // below FitOptions' -1e5
  std::uniform_real_distribution<double> w(0.01, 1.0);
  double worst = 0, worst_entropy = 0;
  for (std::size_t i = 0; i < pool.size(); ++i)
    for (std::size_t j = 0; j < pool.size(); ++j) {
      if (i == j) continue;
      const double wi = w(rng), wj = w(rng);
      const Bingham merged = merge_components(wi, pool[i], wj, pool[j], RunnallsOptions{}.fit);
      const double direct = wi * kl_divergence(pool[i], merged) + wj * kl_divergence(pool[j], merged);
      const double entropy_form = (wi + wj) * merged.entropy() - wi * pool[i].entropy() - wj * pool[j].entropy();
      const double cost = merge_cost(wi, pool[i], wj, pool[j], RunnallsOptions{}.fit);
      CAPTURE(i);
      CAPTURE(j);
      CHECK(cost >= 0);
      // The closed form and the KL sums differ by the fit's rounding and Newton tolerance only; the
      // scale is the entropies involved (|H| up to ~30 nats for these concentrations).
      const double scale = 1 + std::abs(pool[i].entropy()) + std::abs(pool[j].entropy());
      CHECK(std::abs(cost - direct) <= 1e-11 * scale);
      // The entropy form holds where the fit matches the moments: it differs by
      // (w_i + w_j) K_ij . (m_target - m(K_ij)), the fit's moment residual times the concentrations.
      // fit_concentrations leaves residuals up to ~1e-9 for some K (its line search stalls below
      // rounding, e.g. K = (-23.6, -10.8, -3.3)); the KL form above does not depend on it.
      const double moment_scale = (wi + wj) * (1 + merged.kappa().cwiseAbs().maxCoeff());
      CHECK(std::abs(cost - entropy_form) <= 1e-8 * moment_scale);
      worst = std::max(worst, std::abs(cost - direct) / scale);
      worst_entropy = std::max(worst_entropy, std::abs(cost - entropy_form) / moment_scale);
    }
  MESSAGE("largest |cost - direct KL sum| / (1 + |H_i| + |H_j|): " << worst
          << "; largest |cost - entropy form| / ((w_i + w_j)(1 + max|K_ij|)): " << worst_entropy);

  // Tiny weights: the cost shrinks with the weight instead of drowning in a large difference.
  const double tiny = merge_cost(1e-200, pool[0], 1.0, pool[1]);
  CHECK(tiny < 1e-12);
  CHECK_THROWS_WITH_AS(merge_cost(0.0, pool[0], 0.0, pool[1]), doctest::Contains("sum to zero"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(merge_components(-1.0, pool[0], 2.0, pool[1]), doctest::Contains("weight -1"), std::invalid_argument);
}

TEST_CASE("eq. 14: the merge cost bounds the KL divergence between the mixtures, integrated numerically") {
  std::mt19937_64 rng(31415);
  // One merge: KL((w_i B_i + w_j B_j)/(w_i + w_j) || B_ij) <= cost / (w_i + w_j).
  for (int trial = 0; trial < 4; ++trial) {
    const Bingham a = random_bingham(rng, -12, -1), b = random_bingham(rng, -12, -1);
    const double wa = 0.3 + 0.1 * trial, wb = 0.5;
    const BinghamMixture before = BinghamMixture::from_unnormalized({wa, wb}, {a, b});
    const BinghamMixture after(merge_components(wa, a, wb, b));
    const double kl = kl_numeric(before, after);
    const double bound = merge_cost(wa, a, wb, b) / (wa + wb);
    CAPTURE(trial);
    CHECK(kl >= -1e-12);
    CHECK(kl <= bound + 1e-10);
  }
  // A whole reduction 6 -> 2: KL(input || output) <= total_cost = sum_l w_l KL(B_l || B_c(l)).
  const BinghamMixture input = random_mixture(6, rng, -15, -1);
  RunnallsReducer reducer;
  const BinghamMixture output = reducer.reduce(input, 2);
  const ReductionSummary& s = reducer.summary();
  double kl_sum = 0;
  for (std::size_t l = 0; l < input.size(); ++l)
    kl_sum += input.weight(l) * kl_divergence(input.component(l), output.component(reducer.assignment()[l]));
  CHECK(s.total_cost == doctest::Approx(kl_sum).epsilon(1e-9));
  const double kl = kl_numeric(input, output);
  MESSAGE("6 -> 2: KL(input || output) = " << kl << " <= total cost " << s.total_cost);
  CHECK(kl >= 0);
  CHECK(kl <= s.total_cost + 1e-10);
}

TEST_CASE("the greedy order: each merge is the cheapest pair, and the incremental cost table equals recomputation") {
  std::mt19937_64 rng(1618);
  const BinghamMixture input = random_mixture(12, rng, -300, -5);
  RunnallsReducer reducer;
  const BinghamMixture direct = reducer.reduce(input, 4);
  CHECK(reducer.summary().merges == 8);
  // Lazy evaluation: at least the merged pairs, at most what the full table would compute.
  CHECK(reducer.summary().cost_evaluations >= 8);
  CHECK(reducer.summary().cost_evaluations <= 12 * 11 / 2 + (10 + 9 + 8 + 7 + 6 + 5 + 4));

  // One merge per call, each from a fresh cost table, each checked against a brute-force search.
  BinghamMixture m = input;
  while (m.size() > 4) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t bi = 0, bj = 0;
    for (std::size_t i = 0; i < m.size(); ++i)
      for (std::size_t j = i + 1; j < m.size(); ++j) {
        const double c = merge_cost(m.weight(i), m.component(i), m.weight(j), m.component(j), RunnallsOptions{}.fit);
        if (c < best) best = c, bi = i, bj = j;
      }
    const BinghamMixture next = reducer.reduce(m, m.size() - 1);
    CHECK(reducer.assignment()[bi] == reducer.assignment()[bj]);
    CHECK(reducer.summary().final_cost == doctest::Approx(best).epsilon(1e-12));
    m = next;
  }
  // The same merges, but each step's input was renormalized (weights change in the last bit), and
  // the fit amplifies that: dK/dm ~ K^2 for peaked components.
  check_same_mixture(m, direct, 1e-9);
}

TEST_CASE("reduction invariants: never grows, stops at n_max, weights normalized, small mixtures unchanged") {
  std::mt19937_64 rng(42);
  RunnallsReducer runnalls;
  PruningReducer pruning;
  for (MixtureReducer* reducer : {static_cast<MixtureReducer*>(&runnalls), static_cast<MixtureReducer*>(&pruning)}) {
    CAPTURE(reducer->name());
    for (const std::size_t n : {1, 2, 5, 17}) {
      const BinghamMixture input = random_mixture(n, rng, -500, -10);
      for (const std::size_t n_max : {1, 3, 10, 40}) {
        const BinghamMixture out = reducer->reduce(input, n_max);
        const ReductionSummary& s = reducer->summary();
        CAPTURE(n);
        CAPTURE(n_max);
        CHECK(out.size() == std::min(n, n_max));
        CHECK(s.input_components == n);
        CHECK(s.output_components == out.size());
        double sum = 0;
        for (double w : out.weights()) {
          CHECK(w > 0);
          sum += w;
        }
        CHECK(sum == doctest::Approx(1.0).epsilon(1e-15));
        // The assignment: every input goes to an output of the mixture; Runnalls' output weights
        // are the sums of their inputs' weights.
        std::vector<double> assigned(out.size(), 0.0);
        for (std::size_t l = 0; l < n; ++l) {
          const std::uint32_t c = reducer->assignment()[l];
          if (c == MixtureReducer::kRemoved) continue;
          REQUIRE(c < out.size());
          assigned[c] += input.weight(l);
        }
        if (reducer == &runnalls) {
          for (std::size_t c = 0; c < out.size(); ++c) CHECK(out.weight(c) == doctest::Approx(assigned[c]).epsilon(1e-14));
          CHECK(s.merges == n - out.size());
        } else {
          CHECK(s.removed == n - out.size());
        }
        if (n <= n_max) {  // unchanged, bit for bit
          CHECK(s.merges == 0);
          CHECK(s.removed == 0);
          CHECK(s.total_cost == 0);
          for (std::size_t i = 0; i < n; ++i) {
            CHECK(out.weight(i) == input.weight(i));
            CHECK(out.component(i).kappa() == input.component(i).kappa());
            CHECK(out.component(i).basis() == input.component(i).basis());
            CHECK(reducer->assignment()[i] == i);
          }
        }
      }
    }
  }
}

TEST_CASE("two identical components merge into one identical component") {
  std::mt19937_64 rng(7);
  const Bingham cases[] = {Bingham(Eigen::Vector3d(-900, -400, -27), test::random_basis(rng)),
                           Bingham(Eigen::Vector3d(-50, -50, 0), test::random_basis(rng)),  // great circle
                           Bingham(Eigen::Vector3d(-60, -60, -60), test::random_basis(rng)),
                           Bingham::uniform(),
                           Bingham(Eigen::Vector3d(-2e6, -1e6, -3e5), test::random_basis(rng))};
  RunnallsReducer reducer;
  for (const Bingham& b : cases) {
    CAPTURE(b.kappa().transpose());
    const BinghamMixture out = reducer.reduce(BinghamMixture({0.3, 0.7}, {b, b}), 1);
    REQUIRE(out.size() == 1);
    CHECK(out.weight(0) == 1.0);
    const Bingham& m = out.component(0);
    for (int k = 0; k < 3; ++k) CHECK(m.kappa()[k] == doctest::Approx(b.kappa()[k]).epsilon(1e-9));
    // Repeated concentrations leave the basis free within their eigenspace: compare the distributions.
    CHECK(max_abs_diff(m.parameter_matrix(), b.parameter_matrix()) <= 1e-9 * (1 + b.kappa().cwiseAbs().maxCoeff()));
    CHECK(max_abs_diff(m.scatter(), b.scatter()) <= 1e-13);
    CHECK(reducer.summary().total_cost <= 1e-12);
  }
}

TEST_CASE("Fig. 2: a 4-fold symmetric mixture with two components per fold reduces to one per fold") {
  // Folds: rotations by 0, 90, 180, 270 degrees about z of a base orientation; within a fold, two
  // components 20 degrees apart (+-10 degrees about x). Folds are 90 degrees apart.
  const Quaternion base = axis_angle(Eigen::Vector3d(1, 2, 3), 35);
  std::vector<Bingham> components;
  std::vector<Quaternion> centres;
  for (int f = 0; f < 4; ++f) {
    const Quaternion centre = axis_angle(Eigen::Vector3d::UnitZ(), 90.0 * f) * base;
    centres.push_back(centre);
    for (const double side : {-10.0, 10.0})
      components.emplace_back(Eigen::Vector3d(-200, -200, -200),
                              basis_with_mode(centre * axis_angle(Eigen::Vector3d::UnitX(), side)));
  }
  const BinghamMixture input(std::vector<double>(8, 0.125), components);
  RunnallsReducer reducer;
  const BinghamMixture out = reducer.reduce(input, 4);
  REQUIRE(out.size() == 4);
  std::set<std::uint32_t> used;
  for (int f = 0; f < 4; ++f) {
    CAPTURE(f);
    const std::uint32_t c = reducer.assignment()[2 * f];
    CHECK(reducer.assignment()[2 * f + 1] == c);  // merged within the fold
    used.insert(c);
    CHECK(out.weight(c) == doctest::Approx(0.25).epsilon(1e-14));
    CHECK(angular_distance_deg(out.component(c).mode_quaternion(), centres[f]) < 1e-6);
  }
  CHECK(used.size() == 4);  // and never across folds

  // The figure's sequence, 8 -> 1 one merge at a time: the size drops by one per call, weights stay normalized.
  BinghamMixture m = input;
  for (std::size_t n = 7; n >= 1; --n) {
    m = reducer.reduce(m, n);
    CHECK(m.size() == n);
    double sum = 0;
    for (double w : m.weights()) sum += w;
    CHECK(sum == doctest::Approx(1.0).epsilon(1e-15));
  }
}

TEST_CASE("zero, tiny and uniform components") {
  std::mt19937_64 rng(99);
  const double lw[] = {0.0, -std::numeric_limits<double>::infinity(), -690.0, std::log(0.5), std::log(0.2)};
  std::vector<Bingham> c = {Bingham(Eigen::Vector3d(-300, -300, -300), basis_with_mode(axis_angle(Eigen::Vector3d::UnitX(), 0))),
                            random_bingham(rng, -100, -10),
                            Bingham(Eigen::Vector3d(-300, -300, -300), basis_with_mode(axis_angle(Eigen::Vector3d::UnitY(), 120))),
                            Bingham::uniform(),
                            Bingham(Eigen::Vector3d(-40, -40, 0), basis_with_mode(axis_angle(Eigen::Vector3d::UnitZ(), 90)))};
  const BinghamMixture input = BinghamMixture::from_log_weights(lw, c);
  // 5 -> 3, full greedy: the zero weight is removed without a merge; the tiny one (e^-690) is
  // merged, at ~no cost.
  RunnallsReducer reducer({.negligible_weight = 0});
  const BinghamMixture out = reducer.reduce(input, 3);
  const ReductionSummary& s = reducer.summary();
  CHECK(out.size() == 3);
  CHECK(s.removed == 1);
  CHECK(s.merges == 1);
  CHECK(reducer.assignment()[1] == MixtureReducer::kRemoved);
  CHECK(reducer.assignment()[2] != MixtureReducer::kRemoved);
  CHECK(s.total_cost < 1e-12);
  // The default removes the tiny one as negligible instead.
  RunnallsReducer default_reducer;
  const BinghamMixture out_default = default_reducer.reduce(input, 3);
  CHECK(out_default.size() == 3);
  CHECK(default_reducer.summary().removed == 2);
  CHECK(default_reducer.summary().merges == 0);
  CHECK(default_reducer.assignment()[2] == MixtureReducer::kRemoved);
  CHECK(default_reducer.summary().removed_weight < 1e-299);
  // The uniform and great-circle components come back as they were. (Which partner takes the tiny
  // one is decided by rounding noise, and that partner is refitted: equal to the fit's accuracy.)
  for (const std::size_t l : {std::size_t{3}, std::size_t{4}}) {
    CAPTURE(l);
    const Bingham& b = out.component(reducer.assignment()[l]);
    CHECK(max_abs_diff(b.parameter_matrix(), c[l].parameter_matrix()) <= 1e-7 * (1 + c[l].kappa().cwiseAbs().maxCoeff()));
  }
  // Down to 1: the uniform and great-circle components merge like any other.
  const BinghamMixture one = reducer.reduce(input, 1);
  CHECK(one.size() == 1);
  CHECK(one.weight(0) == 1.0);
  CHECK(std::isfinite(reducer.summary().total_cost));
  // All-but-one zero: nothing to merge, the single positive component is returned.
  const double lone[] = {-INFINITY, 0.0, -INFINITY};
  const BinghamMixture single = reducer.reduce(BinghamMixture::from_log_weights(lone, {c[0], c[2], c[4]}), 2);
  CHECK(single.size() == 1);
  CHECK(single.component(0).kappa() == c[2].kappa());
  CHECK(reducer.summary().merges == 0);
  CHECK(reducer.summary().removed == 2);
}

TEST_CASE("negligible weights are removed before merging, never below n_max, and change nothing else") {
  std::mt19937_64 rng(404);
  // 6 components of ordinary weight and 20 between 1e-20 and 1e-60 of them.
  std::vector<double> lw;
  std::vector<Bingham> c;
  for (int i = 0; i < 26; ++i) {
    lw.push_back(i % 4 == 0 && i < 24 ? std::log(0.1 + 0.1 * i) : -46.0 - 4.6 * i);
    c.push_back(random_bingham(rng, -400, -20));
  }
  const BinghamMixture input = BinghamMixture::from_log_weights(lw, c);
  RunnallsReducer fast, full({.negligible_weight = 0});
  const BinghamMixture a = fast.reduce(input, 3), b = full.reduce(input, 3);
  CHECK(fast.summary().removed == 20);
  CHECK(fast.summary().merges == 3);
  CHECK(full.summary().merges == 23);
  CHECK(fast.summary().cost_evaluations < full.summary().cost_evaluations / 10);
  // The full greedy merges the negligible ones first, at costs below its rounding, then makes the
  // same three merges: the same mixture (in another order: a merge keeps the lower slot, which may
  // have been a negligible component's), compared through the ordinary inputs. An ordinary
  // component that took a negligible one was refitted: fit_concentrations reproduces K only to
  // ~1e-8 relative, hence the tolerance on the parameters.
  REQUIRE(a.size() == b.size());
  for (int i = 0; i < 24; i += 4) {
    CAPTURE(i);
    const std::uint32_t ca = fast.assignment()[i], cb = full.assignment()[i];
    CHECK(a.weight(ca) == doctest::Approx(b.weight(cb)).epsilon(1e-12));
    CHECK(max_abs_diff(a.component(ca).parameter_matrix(), b.component(cb).parameter_matrix()) <=
          1e-7 * (1 + a.component(ca).kappa().cwiseAbs().maxCoeff()));
    for (int j = 0; j < 24; j += 4)  // the same groups
      CHECK((fast.assignment()[j] == ca) == (full.assignment()[j] == cb));
  }
  // Never below n_max: 6 ordinary components and n_max = 10 keep the 4 heaviest negligible ones.
  const BinghamMixture ten = fast.reduce(input, 10);
  CHECK(ten.size() == 10);
  CHECK(fast.summary().removed == 16);
  CHECK(fast.summary().merges == 0);
  for (int i = 0; i < 26; ++i) {
    const bool ordinary = i % 4 == 0 && i < 24;
    const bool kept = fast.assignment()[i] != MixtureReducer::kRemoved;
    CHECK(kept == (ordinary || i == 1 || i == 2 || i == 3 || i == 5));  // the four heaviest tiny ones
  }
  CHECK_THROWS_WITH_AS(RunnallsReducer({.negligible_weight = 1.0}), doctest::Contains("negligible_weight = 1 must be in [0, 1)"),
                       std::invalid_argument);
}

TEST_CASE("the default negligible_weight changes an M+R step's reduction by a negligible KL") {
  // The M+R filter's own inputs (28-view model times its 10-component posterior, classifier 0.7 on
  // the seen view): each step's product reduced by the default and by the full greedy
  // (negligible_weight = 0). What the default removes weighs < n x 1e-9 of the heaviest, and
  // KL(full || default), a Monte-Carlo mean over 100k samples of the full result, stays below 1e-7
  // by more than 3 standard errors; the merge costs' sum agrees to 1e-6 relative.
  ViewModelOptions vo;
  vo.directions = training_view_directions();  // the paper's 28 (synthetic.hpp)
  const ViewClassificationModel model(vo);
  MultiplyReduceOptions mo;
  mo.n_max = 10;
  mo.reduction.runnalls.negligible_weight = 0;
  MultiplyReduceFilter filter(mo);
  MixtureMultiplier multiplier;
  RunnallsReducer by_default, full({.negligible_weight = 0});
  BinghamMixture product, a, b;
  std::size_t removed = 0;
  const int steps = test::quick_test_mode() ? 8 : 14;
  for (int t = 0; t < steps; ++t) {
    CAPTURE(t);
    std::vector<double> p(28, 0.3 / 27);
    p[t % 28] = 0.7;
    const double angle = 0.3 * t;
    const Quaternion camera = Quaternion(std::cos(angle), std::sin(angle) * 0.6, std::sin(angle) * 0.8, 0).normalized();
    const BinghamMixture z = model.measurement_mixture(camera, p);
    multiplier.multiply(filter.posterior(), z, product);
    by_default.reduce(product, 10, a);
    full.reduce(product, 10, b);
    const double heaviest = *std::max_element(product.weights().begin(), product.weights().end());
    CHECK(by_default.summary().removed_weight <= product.size() * 1e-9 * heaviest);
    removed += by_default.summary().removed;
    CHECK(by_default.summary().total_cost == doctest::Approx(full.summary().total_cost).epsilon(1e-6));
    const std::size_t n = 100000;
    const QuaternionArray<double> x = sample(b, n, 31 + t);
    std::vector<double> la(n), lb(n);
    b.log_density(x.view(), lb);
    a.log_density(x.view(), la);
    double sum = 0, squares = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double d = lb[i] - la[i];
      sum += d;
      squares += d * d;
    }
    const double kl = sum / n, standard_error = std::sqrt(std::max(0.0, squares / n - kl * kl) / n);
    CHECK(std::abs(kl) + 3 * standard_error < 1e-7);
    filter.step(z);
  }
  CHECK(removed > 0);  // the case is exercised: the later steps' products have negligible components
}

TEST_CASE("pruning keeps the heaviest, renormalizes, and bounds KL(output || input) by -log(kept weight)") {
  std::mt19937_64 rng(5);
  std::vector<Bingham> c;
  for (int i = 0; i < 6; ++i) c.push_back(random_bingham(rng, -14, -2));
  const BinghamMixture input({0.1, 0.3, 0.05, 0.25, 0.2, 0.1}, c);
  PruningReducer pruning;
  const BinghamMixture out = pruning.reduce(input, 3);
  REQUIRE(out.size() == 3);
  // Kept: 1 (0.3), 3 (0.25), 4 (0.2), in input order; 0.75 of the weight.
  CHECK(pruning.assignment()[1] == 0);
  CHECK(pruning.assignment()[3] == 1);
  CHECK(pruning.assignment()[4] == 2);
  CHECK(pruning.assignment()[0] == MixtureReducer::kRemoved);
  CHECK(out.weight(0) == doctest::Approx(0.4).epsilon(1e-15));
  CHECK(out.weight(1) == doctest::Approx(0.25 / 0.75).epsilon(1e-15));
  CHECK(pruning.summary().removed_weight == doctest::Approx(0.25).epsilon(1e-15));
  CHECK(pruning.summary().total_cost == doctest::Approx(-std::log(0.75)).epsilon(1e-15));
  const double kl = kl_numeric(out, input);
  CHECK(kl >= 0);
  CHECK(kl <= pruning.summary().total_cost + 1e-10);
  // Ties keep the earlier component: the two 0.1s (0 and 5) compete for the last of 4 places.
  const BinghamMixture four = pruning.reduce(input, 4);
  CHECK(four.size() == 4);
  CHECK(pruning.assignment()[0] != MixtureReducer::kRemoved);
  CHECK(pruning.assignment()[5] == MixtureReducer::kRemoved);
  // min_weight also prunes a mixture that fits, but never its heaviest component.
  PruningReducer floor({.min_weight = 0.15});
  CHECK(floor.reduce(input, 10).size() == 3);
  PruningReducer high({.min_weight = 0.9});
  CHECK(high.reduce(input, 10).size() == 1);
  CHECK(high.assignment()[1] == 0);
}

TEST_CASE("the same mixture reduces to the same result on 1 and 2 threads") {
  if (bmm::test::allowed_threads() < 2) BMM_SKIP("this process may use only 1 thread: 2 threads would run as 1");
  std::mt19937_64 rng(123);
  const BinghamMixture input = random_mixture(60, rng, -900, -27);
  RunnallsReducer a, b;
  BinghamMixture one, two;
  tbb::task_arena(1).execute([&] { one = a.reduce(input, 5); });
  tbb::task_arena(2).execute([&] { two = b.reduce(input, 5); });
  REQUIRE(one.size() == two.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    CHECK(one.weight(i) == two.weight(i));
    CHECK(one.component(i).kappa() == two.component(i).kappa());
    CHECK(one.component(i).basis() == two.component(i).basis());
  }
  CHECK(a.summary().total_cost == b.summary().total_cost);
  // A reducer reused on a smaller mixture gives what a fresh one gives.
  const BinghamMixture small = random_mixture(9, rng, -200, -20);
  const BinghamMixture reused = a.reduce(small, 3);
  RunnallsReducer fresh_reducer;
  const BinghamMixture fresh = fresh_reducer.reduce(small, 3);
  REQUIRE(reused.size() == fresh.size());
  for (std::size_t i = 0; i < reused.size(); ++i) {
    CHECK(reused.weight(i) == fresh.weight(i));
    CHECK(reused.component(i).basis() == fresh.component(i).basis());
  }
}

TEST_CASE("options, bad input and the factory") {
  const BinghamMixture m(Bingham::uniform());
  RunnallsReducer r;
  CHECK_THROWS_WITH_AS(r.reduce(m, 0), doctest::Contains("n_max = 0; expected at least 1"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(r.reduce(BinghamMixture(), 3), doctest::Contains("no components"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(RunnallsReducer({.grain_size = 0}), doctest::Contains("grain_size must be >= 1"),
                       std::invalid_argument);
  RunnallsOptions bad_fit;
  bad_fit.fit.min_kappa = 1.0;
  CHECK_THROWS_WITH_AS(RunnallsReducer{bad_fit}, doctest::Contains("RunnallsOptions.fit: FitOptions: min_kappa"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(PruningReducer({.min_weight = 1.0}), doctest::Contains("min_weight = 1 must be in [0, 1)"),
                       std::invalid_argument);
  CHECK(RunnallsOptions{}.IsValid());
  CHECK(PruningOptions{}.IsValid());
  CHECK(std::string(make_reducer()->name()) == "runnalls");
  CHECK(std::string(make_reducer({.method = ReductionMethod::pruning})->name()) == "pruning");
  CHECK_THROWS_WITH_AS(make_reducer({.method = static_cast<ReductionMethod>(7)}), doctest::Contains("method must be"),
                       std::invalid_argument);
  // Swapping reducers behind the interface changes nothing else.
  std::unique_ptr<MixtureReducer> reducer = make_reducer({.method = ReductionMethod::pruning});
  std::mt19937_64 rng(1);
  const BinghamMixture big = random_mixture(8, rng, -100, -10);
  CHECK(reducer->reduce(big, 3).size() == 3);
  CHECK(std::string(reducer->summary().reducer) == "pruning");
}
