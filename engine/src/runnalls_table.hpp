#pragma once
// Private to the Runnalls reducer: the lazy key table of its greedy merge (the algorithm is at the
// top of reduction.hpp). Per slot the component's moments and curvature-bound fields; per pair a
// key (a lower bound on the merge cost, or the cost itself), its level and the bound the merge rule
// may use; per row its least partner, found through per-block minima. Member functions inline: the
// driver (runnalls_reducer_simd.cpp) calls them in its innermost loops.
#include "bmm/engine/reduction.hpp"
#include "runnalls_costs.hpp"
#include "runnalls_curvature.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace bmm::reduction_impl {

/// Per slot (the participating input components in input order; a merge keeps the lower slot of the
/// pair): the current weight, scatter, parameter matrix, mode, log F, entropy, |k1| and Bingham.
/// Per pair: the key (a lower bound, or the exact cost) in a full symmetric n x n table (rows are
/// scanned; dead slots and the diagonal hold +inf), and, at s * n + t for s < t, the key's level and
/// the lower bound the merge rule may use. Each row keeps its least partner in the full greedy's
/// order (key, lower slot, higher slot), so the least key overall is a scan of n row minima. When
/// half of the slots are dead, the live ones are renumbered in order and n shrinks (compact).
struct RunnallsTable {
  /// What a pair's key is: only the merge rule's bound (0), also its curvature bound (1), also its
  /// Jensen-Shannon bound (2), the exact cost (3).
  static constexpr std::uint8_t kExact = 3;
  /// Pairs refined together.
  static constexpr std::size_t kBatch = 16;
  /// Tables of at least this many slots are compacted when half of their slots have died.
  static constexpr std::size_t kCompactFrom = 64;
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  std::size_t n = 0;
  std::vector<double> weight, entropy, log_F, kmax;
  std::vector<Eigen::Matrix4d> scatter, parameter;
  std::vector<Eigen::Vector4d> mode;
  std::vector<Bingham> component;
  std::vector<std::uint32_t> live;  // live slots, ascending
  std::vector<double> key;          // full table
  std::vector<double> lower;        // upper triangle
  std::vector<std::uint8_t> level;  // upper triangle
  std::vector<std::uint32_t> best;  // per row: the least partner
  struct Job {
    std::uint32_t a, b;
    std::uint32_t exact = 0, bounds = 0;  // evaluations done
  };
  struct Candidate {
    double key;
    std::uint32_t a, b;
  };
  std::vector<Job> batch;
  // One refinement round's work (at most kBatch pairs): batch indices still to refine, and the
  // Jensen-Shannon and exact-cost jobs of one level with their matrices and eigenvalues.
  std::array<std::uint32_t, kBatch> pending, js_job, exact_job;
  std::array<Eigen::Matrix4d, kBatch> js_matrix, exact_matrix;
  // Both kinds' eigenvalue problems of a level go through the SIMD lanes together (fewer
  // half-empty calls): the Jensen-Shannon ones first, then the exact ones.
  std::array<const double*, 2 * kBatch> level_matrix;  // Matrix4d::data() of js_matrix, exact_matrix
  std::array<Eigen::Vector4d, 2 * kBatch> level_eigen;
  static_assert(sizeof(Eigen::Vector4d) == 4 * sizeof(double), "level_eigen is the kernel's output array");
  std::array<PairCost, kBatch> exact_result;
  std::array<Candidate, kBatch + 1> top;  // the least row minima of a round, sorted
  std::vector<double> fresh;
  std::vector<std::uint32_t> scratch, new_index;
  std::vector<double> out_weights;
  std::vector<Bingham> out_components;
  /// Per slot the curvature bound's fields (field f of slot s at f * n + s), and a merged
  /// component's bounds against every slot.
  std::vector<double> fields, packed_bound;
  /// The live slots' fields compacted (position p at f * n + p; slot live_slot[p], position
  /// position_of[s]), so that a merged component's bounds are computed against the live slots
  /// only (a dead slot leaves by a swap with the last position; each lane's bound depends on its
  /// own pair only, so positions do not change the bits).
  std::vector<double> live_fields;
  std::vector<std::uint32_t> live_slot, position_of;
  std::size_t n_live_fields = 0;

  void copy_fields(std::uint32_t s, std::size_t p) {
    for (int f = 0; f < kCurvatureFields; ++f) live_fields[f * n + p] = fields[f * n + s];
  }
  /// Renumbers the live slots 0 .. L - 1 in their order (so the tie order (key, lower slot,
  /// higher slot) is unchanged) and shrinks every table to L x L: the tables are what the
  /// bookkeeping's time goes into (cache misses), and after L <= n / 2 merges most of an n x n
  /// table is dead. Values are copied, not recomputed: the same bits. `assignment` holds live slots.
  void compact(std::span<std::uint32_t> assignment) {
    const std::size_t L = live.size();
    new_index.resize(n);
    for (std::uint32_t r = 0; r < L; ++r) new_index[live[r]] = r;
    // In place, forwards: every destination index is <= its source (live is ascending, L <= n),
    // and every later source is beyond it.
    for (std::uint32_t r = 0; r < L; ++r) {
      const std::uint32_t s = live[r];
      weight[r] = weight[s];
      entropy[r] = entropy[s];
      log_F[r] = log_F[s];
      kmax[r] = kmax[s];
      scatter[r] = scatter[s];
      parameter[r] = parameter[s];
      mode[r] = mode[s];
      if (r != s) component[r] = component[s];
      row_key[r] = row_key[s];
      best[r] = new_index[best[s]];
    }
    for (int f = 0; f < kCurvatureFields; ++f)
      for (std::uint32_t r = 0; r < L; ++r) fields[f * L + r] = fields[f * n + live[r]];
    for (std::uint32_t r = 0; r < L; ++r)
      for (std::uint32_t q = 0; q < L; ++q) {
        const std::size_t from = static_cast<std::size_t>(live[r]) * n + live[q], to = static_cast<std::size_t>(r) * L + q;
        key[to] = key[from];
        lower[to] = lower[from];
        level[to] = level[from];
      }
    for (std::uint32_t& slot : assignment)
      if (slot != MixtureReducer::kRemoved) slot = new_index[slot];
    n = L;
    for (std::uint32_t r = 0; r < L; ++r) live[r] = r;
    blocks = (n + kBlock - 1) / kBlock;
    for (std::uint32_t r = 0; r < L; ++r) rebuild_blocks(r);  // exact minima: best and row_key stay right
    init_live_fields();
  }
  void init_live_fields() {
    live_fields.resize(kCurvatureFields * n);
    live_slot.resize(n);
    position_of.resize(n);
    n_live_fields = 0;
    for (const std::uint32_t s : live) {
      live_slot[n_live_fields] = s;
      position_of[s] = static_cast<std::uint32_t>(n_live_fields);
      copy_fields(s, n_live_fields++);
    }
  }
  void remove_live_fields(std::uint32_t b) {
    const std::uint32_t p = position_of[b], last_slot = live_slot[--n_live_fields];
    copy_fields(last_slot, p);
    live_slot[p] = last_slot;
    position_of[last_slot] = p;
  }

  std::size_t at(std::uint32_t s, std::uint32_t t) const {
    return s < t ? static_cast<std::size_t>(s) * n + t : static_cast<std::size_t>(t) * n + s;
  }
  double& full(std::uint32_t s, std::uint32_t t) { return key[static_cast<std::size_t>(s) * n + t]; }
  static bool before(const Candidate& x, const Candidate& y) {
    if (x.key != y.key) return x.key < y.key;
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  }
  Candidate row_min(std::uint32_t s) const {
    const std::uint32_t t = best[s];
    return {key[static_cast<std::size_t>(s) * n + t], std::min(s, t), std::max(s, t)};
  }
  /// Row s's entries [kBlock j, kBlock (j + 1)) have a lower bound on their least key in
  /// block_min[s * blocks + j] (exact after rebuild_blocks; a key that goes down lowers it; one that
  /// goes up leaves it, stale but still a bound, until a rescan looks at that block), so that
  /// finding a row's least partner reads `blocks` minima and about one block instead of the n keys
  /// (a row is searched once per refined pair and side; bench_engine_stages times the choice of 32).
  static constexpr std::size_t kBlock = 32;
  std::size_t blocks = 0;
  std::vector<double> block_min;
  /// Per row: the key of its least partner, key(s, best[s]), contiguous so that a round's
  /// selection reads n doubles instead of n scattered table entries.
  std::vector<double> row_key;

  /// The least key of row s's block j (the keys are never NaN).
  double scan_block(std::uint32_t s, std::size_t j) const {
    const double* row = key.data() + static_cast<std::size_t>(s) * n;
    const std::size_t end = std::min(n, (j + 1) * kBlock);
    std::size_t t = j * kBlock;
    double low = kInf;
    constexpr std::size_t L = Batch::size;
    if (L <= kBlock && end - t == kBlock) {
      Batch m(kInf);
      for (; t < end; t += L) m = xsimd::min(m, Batch::load_unaligned(row + t));
      alignas(64) double lanes[L];
      m.store_aligned(lanes);
      for (std::size_t l = 0; l < L; ++l) low = std::min(low, lanes[l]);
      return low;
    }
    for (; t < end; ++t) low = std::min(low, row[t]);
    return low;
  }
  void rebuild_blocks(std::uint32_t s) {
    for (std::size_t j = 0; j < blocks; ++j) block_min[s * blocks + j] = scan_block(s, j);
  }
  /// Entry (s, t) is now `now` (already written): keeps block_min a lower bound.
  void block_changed(std::uint32_t s, std::uint32_t t, double now) {
    double& m = block_min[s * blocks + t / kBlock];
    if (now < m) m = now;
  }
  /// The least partner of s: the least key, and among equal keys the lowest t (which is also the
  /// least pair (min, max) of the row); s itself when every key is +inf. The block of least
  /// (bound, index) is scanned; if its bound was stale it is corrected and the search repeats.
  /// Once it is exact, every other block's keys are >= their bounds >= this one, and an earlier
  /// block of equal bound would have been chosen first: it holds the least key, lowest t first.
  void rescan(std::uint32_t s) {
    double* m = block_min.data() + s * blocks;
    std::size_t j_best = 0;
    double low = 0;
    for (;;) {
      j_best = 0;
      low = m[0];
      for (std::size_t j = 1; j < blocks; ++j)
        if (m[j] < low) low = m[j], j_best = j;  // strictly less: the lowest block among equal bounds
      if (!(low < kInf)) break;  // every bound +inf: every key +inf
      const double exact = scan_block(s, j_best);
      if (exact == low) break;
      m[j_best] = exact;
    }
    std::uint32_t arg = s;
    if (low < kInf) {
      const double* row = key.data() + static_cast<std::size_t>(s) * n;
      std::size_t t = j_best * kBlock;
      while (row[t] != low) ++t;  // the block holds its minimum
      arg = static_cast<std::uint32_t>(t);
    }
    best[s] = arg;
    row_key[s] = low;
  }
  /// Pair (s, t)'s key changed (both table entries already set): keeps best[s] and row_key[s] right.
  void changed(std::uint32_t s, std::uint32_t t) {
    if (best[s] == t) {
      rescan(s);
    } else {
      const Candidate now = row_min(s), with_t{full(s, t), std::min(s, t), std::max(s, t)};
      if (before(with_t, now)) best[s] = t;
      row_key[s] = full(s, best[s]);
    }
  }
  void set_key(std::uint32_t s, std::uint32_t t, double k) {
    full(s, t) = full(t, s) = k;
    block_changed(s, t, k);
    block_changed(t, s, k);
  }
  /// Slot b is dead: its row and column become +inf.
  void kill(std::uint32_t b) {
    for (std::uint32_t t = 0; t < n; ++t) full(t, b) = full(b, t) = kInf;  // the bounds stay valid
    for (std::size_t j = 0; j < blocks; ++j) block_min[b * blocks + j] = kInf;
    row_key[b] = kInf;
  }

  ComponentView view(std::uint32_t s) const { return {weight[s], scatter[s], parameter[s], mode[s], log_F[s]}; }
  /// What the bounds of pair (s, t) are lowered by (see the header).
  double margin(std::uint32_t s, std::uint32_t t) const {
    return (weight[s] + weight[t]) *
           (1e-8 * (1 + std::abs(entropy[s]) + std::abs(entropy[t])) + 1e-13 * (kmax[s] + kmax[t]));
  }
  void set_slot(std::uint32_t s, double w, const Bingham& b) {
    weight[s] = w;
    component[s] = b;
    scatter[s] = b.scatter();
    parameter[s] = b.parameter_matrix();
    mode[s] = b.mode();
    log_F[s] = b.log_normalizer();
    entropy[s] = b.entropy();
    kmax[s] = -b.kappa()[0];
    curvature_fields(w, scatter[s], mode[s], fields.data() + s, n);
  }
  /// The curvature bound of pair (s, t), before the margin.
  double curvature(std::uint32_t s, std::uint32_t t) const {
    double bound = 0;
    curvature_bounds(fields.data() + s, n, fields.data() + t, n, 1, &bound);
    return bound;
  }
  void reserve(std::size_t m) {
    for (auto* v : {&weight, &entropy, &log_F, &kmax, &out_weights, &fresh, &packed_bound}) v->reserve(m);
    fields.reserve(kCurvatureFields * m);
    live_fields.reserve(kCurvatureFields * m);
    live_slot.reserve(m);
    position_of.reserve(m);
    scatter.reserve(m);
    parameter.reserve(m);
    mode.reserve(m);
    component.reserve(m);
    out_components.reserve(m);
    live.reserve(m);
    best.reserve(m);
    scratch.reserve(m);
    new_index.reserve(m);
    key.reserve(m * m);
    block_min.reserve(m * ((m + kBlock - 1) / kBlock));
    row_key.reserve(m);
    lower.reserve(m * m);
    level.reserve(m * m);
    batch.reserve(kBatch);
  }
};

}  // namespace bmm::reduction_impl
