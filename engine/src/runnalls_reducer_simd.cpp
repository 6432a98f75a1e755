// The Runnalls reducer's greedy driver (the algorithm, its lazy bounds and why they hold are at the
// top of bmm/engine/reduction.hpp), compiled per SIMD target (kernels/internal/simd_dispatch.hpp):
// choose the participants, fill the key table with curvature bounds, then repeatedly take the least
// pair, refine it if its key is a bound, merge it if exact. The options and the forwarding are in
// runnalls_reducer.cpp.
#include "bmm/engine/reduction.hpp"

#include "format_number.hpp"
#include "reduction_support.hpp"
#include "runnalls_costs.hpp"
#include "runnalls_curvature.hpp"
#include "runnalls_table.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <span>
#include <string>
#include <vector>

namespace bmm::BMM_SIMD_NS {

using namespace reduction_impl;

namespace {

using Workspace = RunnallsTable;
constexpr std::uint32_t kRemoved = MixtureReducer::kRemoved;

/// Marks in `assignment` the inputs that take part (w.live holds them, ascending) and counts the
/// removed ones in `summary`.
void select_participants(const BinghamMixture& mixture, std::size_t n_max, double negligible_weight,
                         ReductionSummary& summary, std::span<std::uint32_t> assignment, RunnallsTable& w) {
  // The inputs that take part (ascending): weight > 0 (a zero weight is removed exactly, without a
  // merge), then the negligible ones removed, lightest first (ties: the later input first), while
  // more than n_max remain. assignment[l] = 0 marks a participant until slots are numbered.
  std::vector<std::uint32_t>& inputs = w.live;
  inputs.clear();
  for (std::uint32_t l = 0; l < mixture.size(); ++l) {
    if (mixture.weight(l) > 0) {
      inputs.push_back(l);
      assignment[l] = 0;
    } else {
      ++summary.removed;
    }
  }
  if (inputs.size() > n_max && negligible_weight > 0) {
    const double floor = negligible_weight * *std::max_element(mixture.weights().begin(), mixture.weights().end());
    std::vector<std::uint32_t>& light = w.scratch;
    light.clear();
    for (const std::uint32_t l : inputs)
      if (mixture.weight(l) < floor) light.push_back(l);
    std::sort(light.begin(), light.end(), [&](std::uint32_t a, std::uint32_t b) {
      return mixture.weight(a) != mixture.weight(b) ? mixture.weight(a) < mixture.weight(b) : a > b;
    });
    const std::size_t drop = std::min(light.size(), inputs.size() - n_max);
    for (std::size_t r = 0; r < drop; ++r) {
      assignment[light[r]] = kRemoved;
      summary.removed_weight += mixture.weight(light[r]);
    }
    summary.removed += drop;
    std::erase_if(inputs, [&](std::uint32_t l) { return assignment[l] == kRemoved; });
  }
}

/// Fills the table's slots from the participants (w.live), sets w.n and makes w.live the slots.
void fill_slots(const BinghamMixture& mixture, std::span<std::uint32_t> assignment, RunnallsTable& w) {
  std::vector<std::uint32_t>& inputs = w.live;
  // Slots 0 .. n - 1 hold the participants in input order.
  const std::size_t n = inputs.size();
  w.reserve(n);
  w.n = n;
  for (auto* v : {&w.weight, &w.entropy, &w.log_F, &w.kmax}) v->resize(n);
  w.fields.resize(kCurvatureFields * n);
  w.scatter.resize(n);
  w.parameter.resize(n);
  w.mode.resize(n);
  w.component.resize(n);
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t l = inputs[s];
    w.set_slot(s, mixture.weight(l), mixture.component(l));
    assignment[l] = s;  // a slot, mapped to an output index at the end
  }
  std::iota(w.live.begin(), w.live.end(), std::uint32_t{0});  // w.live is `inputs`: n entries
}

/// Every pair's key: its curvature bound less the margin; every row's least partner.
void build_table(RunnallsTable& w, ReductionSummary& summary) {
  const std::size_t n = w.n;
  // The curvature bound of every pair, once (TBB-parallel over rows; each entry alone, so the
  // table does not depend on the thread count), then each row's least partner.
  w.key.resize(n * n);
  w.lower.resize(n * n);
  w.level.assign(n * n, 1);
  w.best.resize(n);
  w.row_key.resize(n);
  w.blocks = (n + Workspace::kBlock - 1) / Workspace::kBlock;
  w.block_min.resize(n * w.blocks);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1), [&](const tbb::blocked_range<std::size_t>& rows) {
    for (std::size_t s = rows.begin(); s != rows.end(); ++s) {
      w.key[s * n + s] = Workspace::kInf;
      double* row = w.key.data() + s * n;
      curvature_bounds(w.fields.data() + s, n, w.fields.data() + s + 1, n, n - s - 1, row + s + 1);
      for (std::size_t t = s + 1; t < n; ++t) {
        const double bound = std::max(0.0, row[t] - w.margin(static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(t)));
        row[t] = w.key[t * n + s] = w.lower[s * n + t] = bound;
      }
    }
  });
  summary.bound_evaluations += n * (n - 1) / 2;
  w.init_live_fields();
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, static_cast<std::uint32_t>(n), 16),
                    [&](const tbb::blocked_range<std::uint32_t>& rows) {
                      for (std::uint32_t s = rows.begin(); s != rows.end(); ++s) {
                        w.rebuild_blocks(s);
                        w.rescan(s);
                      }
                    });
}

/// Fills w.top with the least row minima and returns how many (see the invariant below).
std::size_t front_candidates(RunnallsTable& w) {
  const std::size_t n = w.n;
  // The rows' least pairs in the full greedy's order (each pair once). If the first is an exact
  // cost it is no larger than any key, hence than any cost: the next merge. Otherwise refine the
  // bounds that come before the first exact cost (at most kBatch, in parallel) and look again.
  // One pass keeps the least kBatch + 1 row minima, sorted (insertion: most are rejected by one
  // comparison with the last kept), cut after the first exact cost (nothing behind it is needed).
  // Invariant: top[0, kept) is the sorted prefix of the minima seen so far, up to its first exact
  // cost (then last) and at most kBatch + 1 long.
  constexpr std::size_t cap = Workspace::kBatch + 1;
  std::size_t kept = 0;
  Workspace::Candidate* top = w.top.data();
  auto exact = [&](const Workspace::Candidate& c) { return w.level[w.at(c.a, c.b)] == Workspace::kExact; };
  // Rows are visited in slot order (dead slots have row_key +inf), Batch::size at a time: most
  // are behind the last kept candidate by key alone (one SIMD comparison; ties need the full
  // order, so they pass), and only those that pass are looked at one by one.
  double threshold_key = Workspace::kInf;  // keys above it cannot enter top
  bool last_exact = false;                 // top[kept - 1] is an exact cost
  bool closed = false;                     // kept == cap or last_exact: only what comes before top[kept - 1] enters
  auto visit = [&](std::uint32_t s) {
    const std::uint32_t t = w.best[s];
    const Workspace::Candidate c{w.row_key[s], std::min(s, t), std::max(s, t)};  // row_key[s] is key(s, t)
    const std::uint32_t other = c.a == s ? c.b : c.a;
    if (!(c.a == s || w.best[other] != s)) return;  // listed by its lower slot's row when both agree
    if (closed && !Workspace::before(c, top[kept - 1])) return;
    const bool full = kept == cap;
    std::size_t r = full ? kept - 1 : kept++;  // full: the last one goes
    for (; r > 0 && Workspace::before(c, top[r - 1]); --r) top[r] = top[r - 1];
    top[r] = c;
    // Only the last kept can be exact (top is cut after its first exact cost).
    if (exact(c)) kept = r + 1, last_exact = true;
    else if (full || r + 1 == kept) last_exact = false;  // a bound is now the last one
    closed = kept == cap || last_exact;
    if (closed) threshold_key = top[kept - 1].key;
  };
  {
    constexpr std::size_t L = Batch::size;
    const double* row_key = w.row_key.data();
    std::uint32_t s0 = 0;
    for (; s0 + L <= n; s0 += L) {
      const Batch k = Batch::load_unaligned(row_key + s0);
      if (!xsimd::any((k <= Batch(threshold_key)) & (k < Batch(Workspace::kInf)))) continue;
      for (std::uint32_t s = s0; s < s0 + L; ++s)
        if (row_key[s] <= threshold_key && row_key[s] < Workspace::kInf) visit(s);
    }
    for (std::uint32_t s = s0; s < n; ++s)
      if (row_key[s] <= threshold_key && row_key[s] < Workspace::kInf) visit(s);
  }
  return kept;
}

/// One level of the batch's refinement: each pending pair's key to its next level (curvature
/// bound, Jensen-Shannon bound, exact cost); returns how many stay pending (not exact and not behind
/// `threshold`), kept at the front of w.pending.
std::size_t refine_level(RunnallsTable& w, std::size_t pending, const RunnallsTable::Candidate& threshold,
                         const FitOptions& fit) {
  const std::size_t n = w.n;
  std::size_t n_js = 0, n_exact = 0;
  for (std::size_t r = 0; r < pending; ++r) {
    const std::uint32_t k = w.pending[r];
    const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
    const std::size_t id = static_cast<std::size_t>(a) * n + b;
    if (w.level[id] == 0) {  // the curvature bound
      w.set_key(a, b, w.lower[id] = std::max(w.lower[id], w.curvature(a, b) - w.margin(a, b)));
      w.level[id] = 1;
      ++w.batch[k].bounds;
    } else if (w.level[id] == 1) {  // the Jensen-Shannon bound: eigenvalues of (A_a + A_b) / 2
      w.js_job[n_js] = k;
      w.js_matrix[n_js++] = 0.5 * (w.parameter[a] + w.parameter[b]);
    } else {  // the exact cost: eigenvalues of the merged scatter
      w.exact_job[n_exact] = k;
      w.exact_matrix[n_exact++] = merged_scatter(w.weight[a], w.scatter[a], w.weight[b], w.scatter[b]);
    }
  }
  for (std::size_t r = 0; r < n_js; ++r) w.level_matrix[r] = w.js_matrix[r].data();
  for (std::size_t r = 0; r < n_exact; ++r) w.level_matrix[n_js + r] = w.exact_matrix[r].data();
  eigenvalues_symmetric_4x4(w.level_matrix.data(), n_js + n_exact, w.level_eigen[0].data());
  const Eigen::Vector4d* js_eigen = w.level_eigen.data();
  const Eigen::Vector4d* exact_eigen = w.level_eigen.data() + n_js;
  for (std::size_t r = 0; r < n_js; ++r) {
    const std::uint32_t k = w.js_job[r];
    const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
    const std::size_t id = static_cast<std::size_t>(a) * n + b;
    const double bound = jensen_shannon_from_eigenvalues(w.view(a), w.view(b), js_eigen[r]) - w.margin(a, b);
    w.set_key(a, b, w.lower[id] = std::max(w.lower[id], bound));
    w.level[id] = 2;
    ++w.batch[k].bounds;
  }
  // The fits serially: a level has a few (at most kBatch), each too short to be worth
  // handing to another thread.
  for (std::size_t r = 0; r < n_exact; ++r) {
    const std::uint32_t k = w.exact_job[r];
    const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
    w.exact_result[r] = pair_cost_from_eigenvalues(w.weight[a], w.entropy[a], w.weight[b], w.entropy[b], exact_eigen[r], fit);
  }
  for (std::size_t r = 0; r < n_exact; ++r) {  // the table (and its row minima) serially
    const std::uint32_t k = w.exact_job[r];
    const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
    const std::size_t id = static_cast<std::size_t>(a) * n + b;
    const PairCost& c = w.exact_result[r];
    if (!c.clamped) w.lower[id] = std::max(w.lower[id], c.cost - w.margin(a, b));
    w.set_key(a, b, c.cost);
    w.level[id] = Workspace::kExact;
    ++w.batch[k].exact;
  }
  std::size_t next = 0;
  for (std::size_t r = 0; r < pending; ++r) {
    const std::uint32_t k = w.pending[r];
    const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
    if (w.level[w.at(a, b)] != Workspace::kExact && !Workspace::before(threshold, {w.full(a, b), a, b})) w.pending[next++] = k;
  }
  return next;
}

/// Refines the bounds among the first `kept` candidates that come before the first exact cost.
/// Returns false when there is none (top[0] is then an exact cost: the next merge).
bool refine_front(RunnallsTable& w, std::size_t kept, const FitOptions& fit, ReductionSummary& summary) {
  const Workspace::Candidate* top = w.top.data();
  w.batch.clear();
  std::size_t k_next = 0;  // the first candidate not refined: refining a pair past it is enough
  for (; k_next < kept && w.batch.size() < Workspace::kBatch; ++k_next) {
    const Workspace::Candidate& c = top[k_next];
    if (w.level[w.at(c.a, c.b)] == Workspace::kExact) break;
    w.batch.push_back({c.a, c.b, 0, 0});
  }
  const Workspace::Candidate threshold = k_next < kept ? top[k_next] : Workspace::Candidate{Workspace::kInf, 0, 0};
  if (!w.batch.empty()) {
    // Each pair refined until exact or behind `threshold` (then it would not come to the front
    // next), level by level over the batch, so that the eigenvalue problems of a level are solved
    // a SIMD register at a time; the concentration fits of the exact costs serially. Which pairs
    // are refined, and how far, depends on the keys alone.
    std::size_t pending = w.batch.size();
    for (std::size_t k = 0; k < pending; ++k) w.pending[k] = static_cast<std::uint32_t>(k);
    while (pending > 0) pending = refine_level(w, pending, threshold, fit);
    for (const Workspace::Job& job : w.batch) {
      summary.cost_evaluations += job.exact;
      summary.bound_evaluations += job.bounds;
      w.changed(job.a, job.b);
      w.changed(job.b, job.a);
    }
    return true;
  }
  return false;
}

/// After the merge of b into a: row a's keys, the larger of the merge rule's bound (w.fresh, by
/// live position) and the new curvature bound, each less the margin; then every row minimum that
/// row a or the death of b changes.
void update_merged_row(RunnallsTable& w, std::uint32_t a, std::uint32_t b, std::size_t grain_size,
                       ReductionSummary& summary) {
  const std::size_t n = w.n;
  const std::size_t L = w.live.size();
  // With the new pair's curvature bound (cheap in SIMD; computed now rather than when the pair
  // comes to the front: refining one at a time costs two row scans per pair), against every live
  // slot (compacted fields; a's bound against itself is not used).
  const std::size_t n_lf = w.n_live_fields;
  w.packed_bound.resize(n);
  if (n_lf <= grain_size) {
    curvature_bounds(w.fields.data() + a, n, w.live_fields.data(), n, n_lf, w.packed_bound.data());
  } else {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n_lf, grain_size), [&](const tbb::blocked_range<std::size_t>& r) {
      curvature_bounds(w.fields.data() + a, n, w.live_fields.data() + r.begin(), n, r.size(), w.packed_bound.data() + r.begin());
    });
  }
  for (std::size_t k = 0; k < L; ++k) {
    const std::uint32_t t = w.live[k];
    if (t == a) continue;
    const std::size_t id = w.at(a, t);
    const double m = w.margin(a, t);
    const double bound = std::max({0.0, w.fresh[k] - m, w.packed_bound[w.position_of[t]] - m});
    w.lower[id] = bound;
    w.level[id] = 1;
    w.full(t, a) = w.full(a, t) = bound;
    w.block_changed(t, a, bound);
  }
  w.rebuild_blocks(a);  // row a is new throughout
  summary.bound_evaluations += L - 1;
  for (const std::uint32_t t : w.live) {
    if (t == a) continue;
    if (w.best[t] == a || w.best[t] == b) {
      w.rescan(t);  // its partner changed or vanished
    } else {  // its least partner's key is as it was (row_key[t]): only (t, a) can overtake it
      const double k = w.full(t, a);
      if (k < w.row_key[t] || (k == w.row_key[t] && a < w.best[t])) w.best[t] = a, w.row_key[t] = k;
    }
  }
  w.rescan(a);
}

/// Merges the pair top[0] (an exact cost) and updates the table. Returns false after the last
/// merge (at most n_max slots left; the table is then not updated).
bool merge_front(RunnallsTable& w, std::size_t n_max, const FitOptions& fit, std::size_t grain_size,
                 std::span<std::uint32_t> assignment, ReductionSummary& summary) {
  const Workspace::Candidate* top = w.top.data();
  const std::uint32_t a = top[0].a, b = top[0].b;  // exact: the next merge
  const double c = top[0].key;

  // Merge b into a: the moment match, then the fitted Bingham's own scatter and entropy, so that
  // later costs are exact KL sums for the component the mixture actually holds.
  const Bingham merged = fit_bingham(merged_scatter(w.weight[a], w.scatter[a], w.weight[b], w.scatter[b]), fit);
  const double w_ab = w.weight[a] + w.weight[b];
  w.live.erase(std::find(w.live.begin(), w.live.end(), b));
  for (std::uint32_t& slot : assignment)
    if (slot == b) slot = a;
  ++summary.merges;
  summary.total_cost += c;
  summary.final_cost = c;
  const std::size_t L = w.live.size();
  if (L <= n_max) {  // no costs needed after the last merge
    w.set_slot(a, w_ab, merged);
    w.weight[b] = 0;
    return false;
  }

  // cost(a', t) >= max(cost(a, t), cost(b, t)) - c from the old a's and b's lower bounds, lowered
  // by the margin.
  w.fresh.resize(L);
  for (std::size_t k = 0; k < L; ++k) {
    const std::uint32_t t = w.live[k];
    w.fresh[k] = t == a ? 0.0 : std::max(w.lower[w.at(a, t)], w.lower[w.at(b, t)]) - c;
  }
  w.set_slot(a, w_ab, merged);
  w.weight[b] = 0;
  w.kill(b);
  w.remove_live_fields(b);
  w.copy_fields(a, w.position_of[a]);
  update_merged_row(w, a, b, grain_size, summary);
  return true;
}

/// The live slots, ascending, become `out`; assignment maps input components to output indices.
void write_output(RunnallsTable& w, std::span<std::uint32_t> assignment, BinghamMixture& out) {
  const std::size_t n = w.n;
  // Live slots in ascending order become the output; assignment maps slots to output indices.
  w.out_weights.clear();
  w.out_components.clear();
  std::vector<std::uint32_t>& index_of_slot = w.scratch;
  index_of_slot.resize(n);
  for (const std::uint32_t s : w.live) {
    index_of_slot[s] = static_cast<std::uint32_t>(w.out_weights.size());
    w.out_weights.push_back(w.weight[s]);
    w.out_components.push_back(w.component[s]);
  }
  for (std::uint32_t& slot : assignment)
    if (slot != kRemoved) slot = index_of_slot[slot];
  out.assign_unnormalized(w.out_weights, w.out_components);
}

}  // namespace

/// The reduction of `mixture` (more than n_max components) to at most n_max into `out`.
void runnalls_reduce(RunnallsTable& w, const BinghamMixture& mixture, std::size_t n_max, const RunnallsOptions& options,
                     ReductionSummary& summary, std::span<std::uint32_t> assignment, BinghamMixture& out) {
  select_participants(mixture, n_max, options.negligible_weight, summary, assignment, w);
  fill_slots(mixture, assignment, w);
  if (w.live.size() > n_max) build_table(w, summary);
  while (w.live.size() > n_max) {
    if (w.live.size() * 2 <= w.n && w.n >= RunnallsTable::kCompactFrom) w.compact(assignment);
    const std::size_t kept = front_candidates(w);
    if (refine_front(w, kept, options.fit, summary)) continue;
    if (!merge_front(w, n_max, options.fit, options.grain_size, assignment, summary)) break;
  }
  write_output(w, assignment, out);
}

}  // namespace bmm::BMM_SIMD_NS
