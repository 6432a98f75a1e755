// Runnalls' reduction with lazy cost evaluation against a plain reference greedy (written here: the
// full cost table, recomputed for the merged component, and an O(n^2) scan per merge), merge by
// merge and bit for bit; and the lower bounds it relies on against exact costs and against
// quantities integrated numerically over S^3 (independent of the closed forms).
#include "bmm/engine/reduction.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

using namespace bmm;

namespace {

Bingham random_bingham(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> k(lo, hi);
  return Bingham(Eigen::Vector3d(k(rng), k(rng), k(rng)), test::random_basis(rng));
}

BinghamMixture random_mixture(std::size_t n, std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> w(0.2, 1.0);
  std::vector<double> weights(n);
  std::vector<Bingham> components;
  for (std::size_t i = 0; i < n; ++i) {
    weights[i] = w(rng);
    components.push_back(random_bingham(rng, lo, hi));
  }
  return BinghamMixture::from_unnormalized(std::move(weights), std::move(components));
}

/// Eq. 13 written out: every pair's normalized product, weighted alpha_i beta_j Int B_i B_j.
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

struct Reference {
  std::vector<double> weights;
  std::vector<Bingham> components;
  std::vector<std::uint32_t> assignment;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> merges;  // slots (a < b), in order
  double total_cost = 0;
  std::size_t removed = 0;
  std::size_t cost_evaluations = 0;
};

/// Runnalls' greedy (eq. 14) as plainly as it can be written: the same participant rule as the
/// reducer (positive weights, then the negligible ones removed lightest first while more than n_max
/// remain), every pair's cost in a table, after each merge the merged slot's row recomputed, and
/// the next pair the least (cost, lower slot, higher slot) over all live pairs.
Reference reference_greedy(const BinghamMixture& m, std::size_t n_max, const RunnallsOptions& o) {
  Reference r;
  const std::size_t n_in = m.size();
  r.assignment.assign(n_in, MixtureReducer::kRemoved);
  std::vector<std::uint32_t> inputs;
  for (std::uint32_t l = 0; l < n_in; ++l)
    if (m.weight(l) > 0) inputs.push_back(l);
  r.removed = n_in - inputs.size();
  if (inputs.size() > n_max && o.negligible_weight > 0) {
    const double top = *std::max_element(m.weights().begin(), m.weights().end());
    std::vector<std::uint32_t> light;
    for (const std::uint32_t l : inputs)
      if (m.weight(l) < o.negligible_weight * top) light.push_back(l);
    std::sort(light.begin(), light.end(),
              [&](std::uint32_t a, std::uint32_t b) { return m.weight(a) != m.weight(b) ? m.weight(a) < m.weight(b) : a > b; });
    light.resize(std::min(light.size(), inputs.size() - n_max));
    std::erase_if(inputs, [&](std::uint32_t l) { return std::find(light.begin(), light.end(), l) != light.end(); });
    r.removed += light.size();
  }
  const std::size_t n = inputs.size();
  std::vector<double> w(n);
  std::vector<Bingham> c;
  std::vector<std::uint32_t> slot_of_input(n_in, MixtureReducer::kRemoved);
  for (std::size_t s = 0; s < n; ++s) {
    w[s] = m.weight(inputs[s]);
    c.push_back(m.component(inputs[s]));
    slot_of_input[inputs[s]] = static_cast<std::uint32_t>(s);
  }
  std::vector<bool> live(n, true);
  std::size_t n_live = n;
  std::vector<double> table(n * n, 0.0);
  auto cost = [&](std::size_t a, std::size_t b) {
    ++r.cost_evaluations;
    return merge_cost(w[a], c[a], w[b], c[b], o.fit);
  };
  if (n_live > n_max)
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = a + 1; b < n; ++b) table[a * n + b] = cost(a, b);
  while (n_live > n_max) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t ba = 0, bb = 0;
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = a + 1; b < n; ++b)
        if (live[a] && live[b] && table[a * n + b] < best) best = table[a * n + b], ba = a, bb = b;
    c[ba] = merge_components(w[ba], c[ba], w[bb], c[bb], o.fit);
    w[ba] += w[bb];
    live[bb] = false;
    --n_live;
    for (std::uint32_t& s : slot_of_input)
      if (s == bb) s = static_cast<std::uint32_t>(ba);
    r.merges.emplace_back(static_cast<std::uint32_t>(ba), static_cast<std::uint32_t>(bb));
    r.total_cost += best;
    if (n_live <= n_max) break;
    for (std::size_t t = 0; t < n; ++t)
      if (live[t] && t != ba) table[std::min(ba, t) * n + std::max(ba, t)] = cost(std::min(ba, t), std::max(ba, t));
  }
  std::vector<std::uint32_t> out_index(n, MixtureReducer::kRemoved);
  for (std::size_t s = 0; s < n; ++s)
    if (live[s]) {
      out_index[s] = static_cast<std::uint32_t>(r.weights.size());
      r.weights.push_back(w[s]);
      r.components.push_back(c[s]);
    }
  for (std::size_t l = 0; l < n_in; ++l)
    if (slot_of_input[l] != MixtureReducer::kRemoved) r.assignment[l] = out_index[slot_of_input[l]];
  return r;
}

/// The reducer's result equals the reference's exactly: same assignment, same merged weights,
/// concentrations and bases (bit for bit), same total cost; on 1 and on 2 threads.
void check_against_reference(const BinghamMixture& input, std::size_t n_max, const RunnallsOptions& o) {
  const Reference ref = reference_greedy(input, n_max, o);
  const BinghamMixture expected = BinghamMixture::from_unnormalized(ref.weights, ref.components);
  for (const int threads : {1, 2}) {
    CAPTURE(threads);
    RunnallsReducer reducer(o);
    BinghamMixture out;
    tbb::task_arena(threads).execute([&] { reducer.reduce(input, n_max, out); });
    const ReductionSummary& s = reducer.summary();
    REQUIRE(out.size() == expected.size());
    CHECK(s.merges == ref.merges.size());
    CHECK(s.removed == ref.removed);
    CHECK(s.total_cost == ref.total_cost);
    bool same_assignment = true;
    for (std::size_t l = 0; l < input.size(); ++l) same_assignment &= reducer.assignment()[l] == ref.assignment[l];
    CHECK(same_assignment);
    bool same_output = true;
    for (std::size_t i = 0; i < out.size(); ++i)
      same_output &= out.weight(i) == expected.weight(i) && out.component(i).kappa() == expected.component(i).kappa() &&
                     out.component(i).basis() == expected.component(i).basis();
    CHECK(same_output);
    CHECK(s.cost_evaluations <= ref.cost_evaluations);
    if (threads == 1)
      MESSAGE(input.size() << " -> " << n_max << ": " << s.merges << " merges, " << s.cost_evaluations
                           << " exact costs (the full greedy: " << ref.cost_evaluations << "), " << s.bound_evaluations
                           << " bounds");
  }
}

/// Int_{S^3} exp(x^T A x) dS numerically, in log form relative to the largest eigenvalue.
double log_F_numeric(const Eigen::Matrix4d& A) {
  const double top = Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(A).eigenvalues()[3];
  return top + std::log(test::integrate_sphere([&](const Eigen::Vector4d& x) { return std::exp(x.dot(A * x) - top); }));
}

}  // namespace

TEST_CASE("lazy Runnalls equals the plain greedy: random 280-component products (eq. 13)") {
  std::mt19937_64 rng(280);
  // Peaked, as the paper's view model: weights span hundreds of decades; the full greedy orders
  // every one of the 280 (negligible_weight = 0), and the default removes the negligible ones.
  const BinghamMixture peaked = product(random_mixture(28, rng, -900, -27), random_mixture(10, rng, -900, -27));
  check_against_reference(peaked, 10, RunnallsOptions{.negligible_weight = 0});
  check_against_reference(peaked, 10, RunnallsOptions{});
  // Broad, overlapping components: many pairs of comparable cost.
  const BinghamMixture broad = product(random_mixture(28, rng, -40, -1), random_mixture(10, rng, -20, -1));
  check_against_reference(broad, 10, RunnallsOptions{.negligible_weight = 0});
  check_against_reference(broad, 3, RunnallsOptions{});
}

TEST_CASE("lazy Runnalls equals the plain greedy: identical, great-circle, uniform components, weights 1e-300..1") {
  std::mt19937_64 rng(77);
  const Bingham peaked = random_bingham(rng, -500, -100);
  const Bingham circle(Eigen::Vector3d(-50, -50, 0), test::random_basis(rng));
  std::vector<Bingham> c;
  for (int i = 0; i < 8; ++i) c.push_back(peaked);  // identical
  for (int i = 0; i < 5; ++i) c.push_back(Bingham::uniform());
  for (int i = 0; i < 4; ++i) c.push_back(circle);  // identical great circles
  for (int i = 0; i < 3; ++i) c.push_back(Bingham(Eigen::Vector3d(-30, -30, 0), test::random_basis(rng)));  // great circles
  for (int i = 0; i < 12; ++i) c.push_back(random_bingham(rng, -300, -5));
  c.push_back(Bingham(Eigen::Vector3d(-3e5, -2e5, -1e5), test::random_basis(rng)));  // below FitOptions' -1e5
  // Weights log-uniform over 1e-300 .. 1.
  std::uniform_real_distribution<double> log10w(-300, 0);
  std::vector<double> lw(c.size());
  for (double& l : lw) l = log10w(rng) * std::numbers::ln10;
  const BinghamMixture spread = BinghamMixture::from_log_weights(lw, c);
  for (const std::size_t n_max : {1, 4, 12}) {
    CAPTURE(n_max);
    check_against_reference(spread, n_max, RunnallsOptions{.negligible_weight = 0});
  }
  check_against_reference(spread, 4, RunnallsOptions{});
  // Equal weights: ties between identical pairs, broken by slot order as in the plain greedy.
  const BinghamMixture equal(std::vector<double>(c.size(), 1.0 / c.size()), c);
  for (const std::size_t n_max : {1, 6, 20}) {
    CAPTURE(n_max);
    check_against_reference(equal, n_max, RunnallsOptions{.negligible_weight = 0});
  }
  // All components identical: every cost is (rounding) zero.
  const BinghamMixture same(std::vector<double>(24, 1.0 / 24), std::vector<Bingham>(24, peaked));
  check_against_reference(same, 5, RunnallsOptions{.negligible_weight = 0});
}

TEST_CASE("lazy Runnalls equals the plain greedy: sizes around the reducer's blocks of 32 and SIMD width, with ties") {
  // The reducer keeps each row's least key per block of 32 columns (bounds that may be stale after
  // an increase) and scans row minima 8 at a time: sizes just below, at and above those widths,
  // and repeated components (equal keys, broken by slot order) exercise the block edges, the
  // partial last block and the SIMD tails.
  std::mt19937_64 rng(3233);
  const Bingham a = random_bingham(rng, -200, -20), b = random_bingham(rng, -200, -20);
  for (const std::size_t n : {7u, 9u, 31u, 32u, 33u, 64u, 65u}) {
    CAPTURE(n);
    std::vector<Bingham> c;
    std::vector<double> weights;
    std::uniform_real_distribution<double> w(0.2, 1.0);
    for (std::size_t i = 0; i < n; ++i) {
      // Every third component a copy of a or b with one of two weights: many equal pair costs.
      if (i % 3 == 0) c.push_back(i % 2 == 0 ? a : b), weights.push_back(i % 4 == 0 ? 0.5 : 0.25);
      else c.push_back(random_bingham(rng, -300, -5)), weights.push_back(w(rng));
    }
    const BinghamMixture m = BinghamMixture::from_unnormalized(weights, c);
    for (const std::size_t n_max : {std::size_t{1}, n / 3 + 1}) {
      CAPTURE(n_max);
      check_against_reference(m, n_max, RunnallsOptions{.negligible_weight = 0});
    }
  }
}

namespace {
/// The basis turned by a rotation of `angle` radians about a fixed axis (left quaternion product).
Eigen::Matrix4d turned(const Eigen::Matrix4d& V, double angle) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized() * std::sin(angle / 2);
  const Quaternion q(std::cos(angle / 2), axis.x(), axis.y(), axis.z());
  Eigen::Matrix4d out;
  for (int i = 0; i < 4; ++i) out.col(i) = (q * Quaternion::from_wxyz(V.col(i))).wxyz();
  return out;
}
}  // namespace

TEST_CASE("the lower bounds never exceed the exact merge cost") {
  std::mt19937_64 rng(4242);
  std::vector<Bingham> pool;
  for (int i = 0; i < 10; ++i) pool.push_back(random_bingham(rng, -900, -27));
  for (int i = 0; i < 6; ++i) pool.push_back(random_bingham(rng, -20, 0));
  pool.push_back(Bingham::uniform());
  pool.push_back(Bingham(Eigen::Vector3d(-80, -80, 0), test::random_basis(rng)));
  pool.push_back(Bingham(Eigen::Vector3d(-3e5, -2e5, -1e5), test::random_basis(rng)));
  // Near-identical: the same K with the basis turned slightly; the same basis with K changed.
  const Eigen::Matrix4d V = test::random_basis(rng);
  const Eigen::Vector3d K(-400, -120, -30);
  pool.push_back(Bingham(K, V));
  for (const double angle : {1e-5, 1e-3, 0.05}) pool.push_back(Bingham(K, turned(V, angle)));
  pool.push_back(Bingham(K * 1.001, V));
  pool.push_back(Bingham(K * 2.0, V));
  const double weights[] = {1e-300, 1e-20, 1e-3, 0.2, 0.5, 1.0};
  std::uniform_int_distribution<int> pick(0, 5);
  double worst_curvature = 0, worst_js = 0;
  int pairs = 0;
  for (std::size_t i = 0; i < pool.size(); ++i)
    for (std::size_t j = 0; j < pool.size(); ++j) {
      if (i == j) continue;
      for (int rep = 0; rep < 2; ++rep) {
        const double wi = weights[pick(rng)], wj = weights[pick(rng)];
        const double cost = merge_cost(wi, pool[i], wj, pool[j], RunnallsOptions{}.fit);
        const double curvature = detail::runnalls_curvature_bound(wi, pool[i], wj, pool[j]);
        const double js = detail::runnalls_jensen_shannon_bound(wi, pool[i], wj, pool[j]);
        // The reducer lowers each bound by W 1e-8 (1 + |H_i| + |H_j|) + ...; here the bounds must
        // hold with a margin 1000 times smaller.
        const double slack = (wi + wj) * 1e-11 * (1 + std::abs(pool[i].entropy()) + std::abs(pool[j].entropy()));
        CAPTURE(i);
        CAPTURE(j);
        CAPTURE(wi);
        CAPTURE(wj);
        CHECK(curvature <= cost + slack);
        CHECK(js <= cost + slack);
        if (cost > 1e-12 * (wi + wj)) {
          worst_curvature = std::max(worst_curvature, curvature / cost);
          worst_js = std::max(worst_js, js / cost);
        }
        ++pairs;
      }
    }
  MESSAGE(pairs << " pairs: largest bound / cost: curvature " << worst_curvature << ", Jensen-Shannon " << worst_js);
}

TEST_CASE("the bounds against numerically integrated costs and Jensen-Shannon divergences") {
  // Smooth components (|k| <= 15) so that the product rule over S^3 is accurate to ~1e-12.
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 6; ++trial) {
    const Bingham a = random_bingham(rng, -15, -1), b = random_bingham(rng, -15, -1);
    const double wa = 0.1 + 0.15 * trial, wb = 0.6;
    const double W = wa + wb, p = wa / W;
    const Bingham m = merge_components(wa, a, wb, b, RunnallsOptions{}.fit);
    // Everything from the parameter matrices and numeric integrals: normalizers included.
    const Eigen::Matrix4d Aa = a.parameter_matrix(), Ab = b.parameter_matrix(), Am = m.parameter_matrix();
    const double lFa = log_F_numeric(Aa), lFb = log_F_numeric(Ab), lFm = log_F_numeric(Am);
    auto log_pa = [&](const Eigen::Vector4d& x) { return x.dot(Aa * x) - lFa; };
    auto log_pb = [&](const Eigen::Vector4d& x) { return x.dot(Ab * x) - lFb; };
    auto log_pm = [&](const Eigen::Vector4d& x) { return x.dot(Am * x) - lFm; };
    const double kl_a = test::integrate_sphere([&](const Eigen::Vector4d& x) { return std::exp(log_pa(x)) * (log_pa(x) - log_pm(x)); });
    const double kl_b = test::integrate_sphere([&](const Eigen::Vector4d& x) { return std::exp(log_pb(x)) * (log_pb(x) - log_pm(x)); });
    const double cost_numeric = wa * kl_a + wb * kl_b;
    // JS_pi = H(mixture) - pi H(a) - (1 - pi) H(b) = pi KL(a || mix) + (1 - pi) KL(b || mix).
    auto log_mix = [&](const Eigen::Vector4d& x) { return std::log(p * std::exp(log_pa(x)) + (1 - p) * std::exp(log_pb(x))); };
    const double js_numeric =
        test::integrate_sphere([&](const Eigen::Vector4d& x) {
          return p * std::exp(log_pa(x)) * (log_pa(x) - log_mix(x)) + (1 - p) * std::exp(log_pb(x)) * (log_pb(x) - log_mix(x));
        });
    const double cost = merge_cost(wa, a, wb, b, RunnallsOptions{}.fit);
    const double curvature = detail::runnalls_curvature_bound(wa, a, wb, b);
    const double js = detail::runnalls_jensen_shannon_bound(wa, a, wb, b);
    CAPTURE(trial);
    CHECK(cost == doctest::Approx(cost_numeric).epsilon(1e-9));
    // The chain of the header: bound <= W JS_pi <= cost (the mixture's entropy is at most the
    // moment-matched Bingham's).
    CHECK(js <= W * js_numeric + 1e-12);
    CHECK(W * js_numeric <= cost_numeric + 1e-12);
    CHECK(curvature <= cost_numeric + 1e-12);
    MESSAGE("trial " << trial << ": cost " << cost_numeric << ", W JS " << W * js_numeric << ", JS bound " << js
                     << ", curvature bound " << curvature);
  }
}

TEST_CASE("after a merge: cost(N, Z) >= max(cost(X, Z), cost(Y, Z)) - cost(X, Y)") {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> weight(0.01, 1.0);
  double tightest = std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < 300; ++trial) {
    const double lo = trial % 3 == 0 ? -20 : -900;
    const Bingham x = random_bingham(rng, lo, -1), y = random_bingham(rng, lo, -1), z = random_bingham(rng, lo, -1);
    const double wx = weight(rng), wy = weight(rng), wz = weight(rng);
    const FitOptions fit = RunnallsOptions{}.fit;
    const Bingham n = merge_components(wx, x, wy, y, fit);
    const double lhs = merge_cost(wx + wy, n, wz, z, fit);
    const double rhs = std::max(merge_cost(wx, x, wz, z, fit), merge_cost(wy, y, wz, z, fit)) - merge_cost(wx, x, wy, y, fit);
    const double scale = (wx + wy + wz) * 1e-9 * (1 + std::abs(x.entropy()) + std::abs(y.entropy()) + std::abs(z.entropy()));
    CAPTURE(trial);
    CHECK(lhs >= rhs - scale);
    tightest = std::min(tightest, (lhs - rhs) / (wx + wy + wz));
  }
  MESSAGE("least (cost(N, Z) - bound) / W over 300 triples: " << tightest);
}

TEST_CASE("4 x 4 Jacobi eigenvalues match Eigen's solver, also for repeated and zero eigenvalues") {
  std::mt19937_64 rng(12);
  std::vector<Eigen::Matrix4d> cases;
  for (int i = 0; i < 50; ++i) cases.push_back(random_bingham(rng, -900, -1).scatter());
  cases.push_back(Bingham::uniform().scatter());                                          // 1/4 I
  cases.push_back(Bingham(Eigen::Vector3d(-50, -50, 0), test::random_basis(rng)).scatter());  // repeated pairs
  cases.push_back(Bingham(Eigen::Vector3d(-1e9, -1e9, -1e9), test::random_basis(rng)).scatter());
  Eigen::Matrix4d rank_one = Eigen::Matrix4d::Zero();
  rank_one(2, 2) = 1;
  cases.push_back(rank_one);
  cases.push_back(Bingham(Eigen::Vector3d(-30, -20, -10), test::random_basis(rng)).parameter_matrix());  // negative
  for (const Eigen::Matrix4d& M : cases) {
    const Eigen::Vector4d a = detail::symmetric_eigenvalues_4x4(M);
    const Eigen::Vector4d b = Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(M, Eigen::EigenvaluesOnly).eigenvalues();
    const double scale = M.cwiseAbs().maxCoeff();
    CAPTURE(M);
    for (int k = 0; k < 4; ++k) CHECK(std::abs(a[k] - b[k]) <= 1e-14 * scale);
    CHECK(std::is_sorted(a.data(), a.data() + 4));
  }
}
