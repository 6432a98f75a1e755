// The candidates of a sample-consensus round (bmm/engine/mixture_fit.hpp, steps 1 and 2): the
// scoring subset, a trial's random local subset and its Bingham fit, the refinement of a candidate
// on its inliers and its floored log-likelihood score.
#include "consensus.hpp"

#include "bmm/kernels/prefix_search.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <utility>
#include <vector>

namespace bmm::fit_impl {
namespace {

using Workspace = ConsensusWorkspace;

/// Index j with cumulative[j - 1] <= t < cumulative[j] (cumulative ascending, t in [0, last)).
std::size_t draw_cumulative(const std::vector<double>& cumulative, double t) {
  const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), t);
  return std::min<std::size_t>(static_cast<std::size_t>(it - cumulative.begin()), cumulative.size() - 1);
}

/// The k nearest of scoring entry seed_j (sign-free closeness (q . q_seed)^2, the seed's own
/// source sample excluded) into scratch.order: those of the buckets nearer than the edge bucket in
/// index order, then the edge bucket's nearest.
void nearest_of_seed(Workspace& work, Workspace::Scratch& scratch, QuaternionSpan<double> S, std::size_t seed_j,
                     std::size_t k_near) {
  const std::size_t m = S.size();
  const Quaternion a = S[seed_j];
  scratch.closeness.resize(m);
  for (std::size_t j = 0; j < m; ++j) {
    const double d = a.w * S.w[j] + a.x * S.x[j] + a.y * S.y[j] + a.z * S.z[j];
    scratch.closeness[j] = d * d;
  }
  // The k nearest by a bucket select on sin(angle / 2) = sqrt(1 - closeness) (64 buckets):
  // count, find the bucket where the count reaches k, take everything nearer and the nearest
  // of that bucket (closer first, then lower index). Exact; only the edge bucket is sorted.
  constexpr int kBuckets = 64;
  scratch.bucket.resize(m);
  scratch.order.resize(m);
  scratch.edge.resize(m);
  const std::size_t seed_source = work.scoring_index[seed_j];
  {
    // Plain pointer loops (no aliasing through the vectors' sizes): the bucket loop vectorizes;
    // four interleaved histograms keep repeated buckets from waiting on each other's counts.
    const double* c = scratch.closeness.data();
    const std::size_t* source = work.scoring_index.data();
    std::uint8_t* bucket = scratch.bucket.data();
    for (std::size_t j = 0; j < m; ++j) {
      const double d = std::sqrt(std::max(0.0, 1.0 - c[j]));
      const int nearest = std::min(kBuckets - 1, static_cast<int>(d * kBuckets));
      bucket[j] = static_cast<std::uint8_t>(source[j] == seed_source ? kBuckets : nearest);  // the seed itself
    }
  }
  std::array<std::array<std::uint32_t, kBuckets + 1>, 4> counts{};
  for (std::size_t j = 0; j < m; ++j) ++counts[j & 3][scratch.bucket[j]];
  int edge = 0;
  std::size_t below = 0;
  const auto histogram = [&](int b) { return counts[0][b] + counts[1][b] + counts[2][b] + counts[3][b]; };
  while (edge < kBuckets && below + histogram(edge) < k_near) below += histogram(edge++);
  // One branch-free pass: the nearer samples in index order, the edge bucket's aside.
  std::size_t n_below = 0, n_edge = 0;
  {
    const std::uint8_t* bucket = scratch.bucket.data();
    std::uint32_t* order = scratch.order.data();
    std::uint32_t* at_edge = scratch.edge.data();
    for (std::uint32_t j = 0; j < m; ++j) {
      order[n_below] = j;
      n_below += bucket[j] < edge;
      at_edge[n_edge] = j;
      n_edge += bucket[j] == edge;
    }
  }
  scratch.order.resize(n_below);
  if (edge < kBuckets) {
    // The edge bucket's nearest, closer first (ties: lower index): a strict total order, so the
    // result does not depend on the order in which they were collected.
    const auto less = [&](std::uint32_t i, std::uint32_t j) {
      return scratch.closeness[i] > scratch.closeness[j] || (scratch.closeness[i] == scratch.closeness[j] && i < j);
    };
    const auto e = scratch.edge.begin();
    const auto mid = e + static_cast<std::ptrdiff_t>(k_near - below);
    std::partial_sort(e, mid, e + static_cast<std::ptrdiff_t>(n_edge), less);
    scratch.order.insert(scratch.order.end(), e, mid);
  }
}

/// The trial's subset of the scoring subset into chosen[0, n): a seed drawn by weight, then the
/// others among its k_near nearest (k_near > 0) or from the whole subset; returns n.
std::size_t choose_subset(Workspace& work, Workspace::Scratch& scratch, QuaternionSpan<double> S, std::size_t k_near,
                          const SampleConsensusOptions& o, RandomStream& rng, std::array<std::size_t, 256>& chosen) {
  const std::size_t m = S.size();
  const std::size_t seed_j = draw_cumulative(work.scoring_cumulative, rng.uniform() * work.scoring_cumulative.back());
  std::size_t n_chosen = 0;
  chosen[n_chosen++] = seed_j;
  auto distinct = [&](std::size_t j) {
    for (std::size_t c = 0; c < n_chosen; ++c)
      if (work.scoring_index[chosen[c]] == work.scoring_index[j]) return false;
    return true;
  };
  // At most subset_size samples (all of a small scoring subset), at least kMinimalSubset distinct.
  const std::size_t want = std::min(static_cast<std::size_t>(o.subset_size), m);
  if (k_near > 0) {
    nearest_of_seed(work, scratch, S, seed_j, k_near);
    const std::size_t k = scratch.order.size();
    // Partial Fisher-Yates over the k nearest, skipping repeats of a drawn sample.
    for (std::size_t p = 0; p < k && n_chosen < want; ++p) {
      const std::size_t r = p + std::min(k - p - 1, static_cast<std::size_t>(rng.uniform() * static_cast<double>(k - p)));
      std::swap(scratch.order[p], scratch.order[r]);
      if (distinct(scratch.order[p])) chosen[n_chosen++] = scratch.order[p];
    }
  } else {
    // Glover: distinct samples drawn from the whole remaining set (here: its scoring subset).
    for (int attempt = 0; attempt < 64 * o.subset_size && n_chosen < want; ++attempt) {
      const std::size_t j = draw_cumulative(work.scoring_cumulative, rng.uniform() * work.scoring_cumulative.back());
      if (distinct(j)) chosen[n_chosen++] = j;
    }
  }
  return n_chosen;
}

/// Draws m entries (n = src.total > m samples) without weights: stratified ranks u_j n.
void draw_unweighted(Workspace& work, const Blocks& src, std::size_t m, std::size_t b, RandomStream& rng) {
  const std::size_t n = src.total;
  std::size_t base = 0;  // rank of block b's first sample
  for (std::size_t j = 0; j < m; ++j) {
    const double u = (static_cast<double>(j) + rng.uniform()) / static_cast<double>(m);
    const std::size_t target = std::min(n - 1, static_cast<std::size_t>(u * static_cast<double>(n)));
    while (base + src.count[b] <= target) base += src.count[b++];
    work.scoring_index[j] = b * kBlock + (target - base);
    work.scoring_weight[j] = 1.0;
  }
}

/// Draws m entries proportional to weight (stratified targets t_j = u_j src_weight), then merges
/// the repeats of a sample into one entry; returns the number of entries.
std::size_t draw_weighted(Workspace& work, const Blocks& src, double src_weight, std::size_t m, std::size_t b,
                          RandomStream& rng) {
  const std::size_t nb = src.count.size();
  double base = 0;             // weight of the blocks before b
  std::size_t i = b * kBlock;  // current sample: base + prefix[i] is the weight up to it
  const double* prefix = src.prefix.data();
  for (std::size_t j = 0; j < m; ++j) {
    const double t = (static_cast<double>(j) + rng.uniform()) / static_cast<double>(m) * src_weight;
    while (base + src.block_weight[b] <= t) {
      std::size_t next = b + 1;
      while (next < nb && src.count[next] == 0) ++next;
      if (next == nb) break;  // rounding at the very end: stay in the last block
      base += src.block_weight[b];
      b = next;
      i = b * kBlock;
    }
    // The first i with base + prefix[i] > t (or the block's last): base + prefix is nondecreasing.
    i = first_prefix_above(prefix, i, b * kBlock + src.count[b], base, t);
    work.scoring_index[j] = i;
    work.scoring_weight[j] = 1.0;
  }
  // The draws are ascending in i: repeats of a sample are adjacent.
  std::size_t k = 0;
  for (std::size_t j = 0; j < m; ++j) {
    if (k > 0 && work.scoring_index[j] == work.scoring_index[k - 1]) {
      work.scoring_weight[k - 1] = std::min(kMaxScoringEntryWeight, work.scoring_weight[k - 1] + 1.0);
    } else {
      work.scoring_index[k] = work.scoring_index[j];
      work.scoring_weight[k++] = 1.0;
    }
  }
  return k;
}

}  // namespace

/// Fills the scoring subset from `src`: all of it if it has at most m samples (with their weights,
/// capped at kMaxScoringEntryWeight times their mean), else m stratified draws u_j = (j + U_j) / m
/// with probability proportional to weight (weights then 1: the draw carries them). scoring_index
/// holds each draw's position in src. Repeated draws of one sample (a heavy one: weight above
/// src_weight / m) are merged into one entry, so that the subset's entries are distinct samples,
/// of weight min(draws, kMaxScoringEntryWeight). Returns the subset size (entries).
std::size_t draw_scoring_subset(ConsensusWorkspace& work, const Blocks& src, double src_weight, std::size_t m,
                                RandomStream& rng) {
  const std::size_t n = src.total, nb = src.count.size();
  std::size_t size = std::min(n, m);
  if (work.scoring.size() < size) work.scoring.resize(size);
  work.scoring_weight.resize(size);
  work.scoring_index.resize(size);
  if (n <= m) {
    // Weights capped alike: at kMaxScoringEntryWeight times the mean weight.
    const double cap = kMaxScoringEntryWeight * src_weight / static_cast<double>(n);
    std::size_t j = 0;
    for (std::size_t b = 0; b < nb; ++b)
      for (std::size_t i = b * kBlock; i < b * kBlock + src.count[b]; ++i, ++j) {
        work.scoring_index[j] = i;
        work.scoring_weight[j] = std::min(src.weight(i), cap);
      }
  } else {
    // One merge-like walk over the blocks (whole blocks skipped by their count or weight); the
    // targets are ascending by construction.
    std::size_t b = 0;
    while (src.count[b] == 0) ++b;  // n > m > 0: some block holds samples
    if (src.w.empty()) {
      draw_unweighted(work, src, m, b, rng);
    } else {
      size = draw_weighted(work, src, src_weight, m, b, rng);
      work.scoring_index.resize(size);
      work.scoring_weight.resize(size);
    }
  }
  auto out = work.scoring.mutable_view();
  for (std::size_t j = 0; j < size; ++j) out.set(j, src.q[work.scoring_index[j]]);
  work.scoring_cumulative.resize(size);
  double c = 0;
  for (std::size_t j = 0; j < size; ++j) work.scoring_cumulative[j] = c += work.scoring_weight[j];
  return size;
}

void run_trial(Workspace& work, const Round& round, const SampleConsensusOptions& o, int t) {
  Workspace::Trial& trial = work.trials[t];
  trial.valid = false;
  trial.score = -std::numeric_limits<double>::infinity();
  Workspace::Scratch& scratch = work.local();
  RandomStream rng(round.seed, round.stream0 + 1 + static_cast<std::uint64_t>(t));
  const QuaternionSpan<double> S = round.scoring.q;
  const FitOptions& candidate_fit = *round.candidate_fit;
  std::array<std::size_t, 256> chosen;
  const std::size_t n_chosen = choose_subset(work, scratch, S, round.k_near, o, rng, chosen);
  if (n_chosen < kMinimalSubset) return;  // too few distinct samples near the seed
  // The candidate's shape from the positions of its distinct samples, each counted once (the
  // seed was drawn by weight already; weighting again would let a heavy entry alone set it).
  Moments mo;
  for (std::size_t c = 0; c < n_chosen; ++c) {
    const std::size_t j = chosen[c];
    const double f = 1.0, w = S.w[j], x = S.x[j], y = S.y[j], z = S.z[j];
    const double v[10] = {w * w, w * x, w * y, w * z, x * x, x * y, x * z, y * y, y * z, z * z};
    for (int q = 0; q < 10; ++q) mo.s[q] += f * v[q];
    mo.weight += f;
  }
  try {
    trial.candidate = fit_bingham(mo.scatter(), candidate_fit);
  } catch (const std::exception&) {
    return;  // a degenerate subset: no candidate
  }
  trial.candidate = refine(trial.candidate, round.scoring, round.tau, o.candidate_refinement_passes, candidate_fit, scratch);
  trial.score = score(trial.candidate, round.scoring, round.tau_score, scratch);
  trial.valid = true;
}

Bingham refine(Bingham b, const ScoringSet& S, double tau, int passes, const FitOptions& fit,
               ConsensusWorkspace::Scratch& scratch) {
  const std::size_t m = S.q.size();
  scratch.log_density.resize(m);
  scratch.factor.resize(m);
  scratch.mask.resize(m);
  scratch.previous_mask.assign(m, 2);
  for (int pass = 0; pass < passes; ++pass) {
    bingham_log_density<double>(coefficients_of(b), S.q, scratch.log_density);
    // Plain pointers (no aliasing through the vectors): the loop vectorizes.
    const double* l = scratch.log_density.data();
    const double* w = S.w.data();
    double* f = scratch.factor.data();
    unsigned char* mask = scratch.mask.data();
    const unsigned char* previous = scratch.previous_mask.data();
    unsigned changed = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const bool in = l[j] > tau;
      mask[j] = in;
      f[j] = in ? w[j] : 0.0;
      changed |= static_cast<unsigned>(in != previous[j]);
    }
    if (changed == 0) break;
    Moments in;
    accumulate_moments(S.q, scratch.factor.data(), in);
    // Fewer than kMinimalSubset effective distinct inliers: the refit would be the shape of a heavy
    // entry (a resampled particle's copies), not of the samples around it; stop.
    if (in.effective_count() < static_cast<double>(kMinimalSubset)) break;
    try {
      b = fit_bingham(in.scatter(), fit);
    } catch (const std::exception&) {
      break;
    }
    std::swap(scratch.mask, scratch.previous_mask);
  }
  return b;
}

double score(const Bingham& b, const ScoringSet& S, double tau_s, ConsensusWorkspace::Scratch& scratch) {
  const std::size_t m = S.q.size();
  scratch.log_density.resize(m);
  bingham_log_density<double>(coefficients_of(b), S.q, scratch.log_density);
  double sum = 0;
  for (std::size_t j = 0; j < m; ++j) sum += S.w[j] * std::max(0.0, scratch.log_density[j] - tau_s);
  return sum;
}

}  // namespace bmm::fit_impl
