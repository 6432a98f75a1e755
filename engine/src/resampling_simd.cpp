// The resampler's SIMD work (contracts in bmm/engine/resampling.hpp), compiled per SIMD target
// (kernels/internal/simd_dispatch.hpp): the Resampler's member templates specialized for this
// target's Tag; the options, the checks of reserve and the forwarding are in resampling.cpp.
#include "bmm/engine/resampling.hpp"

#include "bmm/kernels/random.hpp"
#include "format_number.hpp"
#include "simd_counts.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace bmm::BMM_SIMD_NS {

/// The tag of this target's specializations.
struct Tag {};

namespace {

using detail::format_number;
using Batch = xsimd::batch<double>;
constexpr std::size_t kLanes = Batch::size;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kMaxIndex = std::numeric_limits<std::uint32_t>::max();

std::size_t block_count(std::size_t n, std::size_t block) { return (n + block - 1) / block; }

/// Runs body(b, begin, end) for the fixed blocks [b B, min(n, (b + 1) B)), TBB-parallel. Each block
/// is one unit of work whatever the partition, so results never depend on the thread count.
template <class Body>
void for_each_block(std::size_t n, std::size_t block, Body&& body) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, block_count(n, block), 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t b = r.begin(); b != r.end(); ++b)
                        body(b, b * block, std::min(n, (b + 1) * block));
                    });
}

/// In-place inclusive prefix sums of x[0..n) of nonnegative terms; returns the total (= x[n - 1]).
/// The sums are sequential (x_0 + x_1 + ... in order), so they never decrease and a zero term
/// repeats the previous sum exactly (a zero weight gets an empty interval, not an ulp). A single
/// chain would wait one addition latency per term; four quarters of the range run as four
/// independent chains, then quarters 2-4 are shifted by the sums before them. The shifted first
/// value of a quarter is local + offset and the offset is the previous quarter's last local + its
/// offset: the same rounded sum as a single chain's boundary, so the result stays nondecreasing.
inline double prefix_sums(double* x, std::size_t n) {
  const std::size_t q = n / 4;
  double* p0 = x;
  double* p1 = x + q;
  double* p2 = x + 2 * q;
  double* p3 = x + 3 * q;
  double c0 = 0, c1 = 0, c2 = 0, c3 = 0;
  for (std::size_t t = 0; t < q; ++t) {
    p0[t] = c0 += p0[t];
    p1[t] = c1 += p1[t];
    p2[t] = c2 += p2[t];
    p3[t] = c3 += p3[t];
  }
  for (std::size_t t = 4 * q; t < n; ++t) x[t] = c3 += x[t];  // the rest of the last quarter
  auto shift = [](double* p, std::size_t len, double offset) {
    const Batch o(offset);
    std::size_t t = 0;
    for (; t + kLanes <= len; t += kLanes) (Batch::load_unaligned(p + t) + o).store_unaligned(p + t);
    for (; t < len; ++t) p[t] += offset;  // a plain addition either way: the same rounding
  };
  double offset = c0;
  shift(p1, q, offset);
  offset += c1;
  shift(p2, q, offset);
  offset += c2;
  shift(p3, n - 3 * q, offset);
  return offset + c3;
}

/// Loads n < kLanes values padded with `pad`.
inline Batch load_partial(const double* p, std::size_t n, double pad) {
  alignas(64) double t[kLanes];
  for (std::size_t k = 0; k < kLanes; ++k) t[k] = k < n ? p[k] : pad;
  return Batch::load_aligned(t);
}

inline void store_partial(Batch v, double* p, std::size_t n) {
  alignas(64) double t[kLanes];
  v.store_aligned(t);
  std::copy(t, t + n, p);
}

/// a x + b, rounded once where the CPU has FMA: spelled out so that every copy of the expression
/// rounds alike, whatever the compiler would contract.
inline Batch affine(Batch a, Batch x, Batch b) {
#if defined(__FMA__)
  return xsimd::fma(a, x, b);
#else
  return a * x + b;  // no FMA instruction: nothing to contract
#endif
}

inline double first_lane(Batch v) {
  alignas(64) double t[kLanes];
  v.store_aligned(t);
  return t[0];
}

/// First i in [lo, hi] with pred(i), given that pred is monotone (false..., true...) and pred(hi).
template <class Pred>
std::size_t first_true(std::size_t lo, std::size_t hi, Pred&& pred) {
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (pred(mid)) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}

/// Ancestors from the counts N(i) = #{outputs below particle i's upper end}, N monotone with
/// N(last) = M' = out.size(): output j descends from the i with N(i - 1) <= j < N(i). Per output block
/// [j0, j1): a0, a1 the ancestors of j0 and j1 - 1 (binary searches); out[N(i)] = i + 1 for
/// i = a0 .. a1 - 1 in order (those positions lie in (j0, j1 - 1]; a particle without offspring is
/// overwritten by the next), then a running maximum fills the remaining outputs. No branch depends
/// on the weights. Count::chunk(i, top, n), where present, gives min(N, top) for kLanes consecutive
/// particles at once (bit-identical to N(i): the same operations).
template <class Count>
void ancestors_from_counts(const Count& N, std::size_t last, std::span<std::uint32_t> out, std::size_t block) {
  const std::size_t m = out.size();
  for_each_block(m, block, [&](std::size_t, std::size_t j0, std::size_t j1) {
    const std::size_t a0 = first_true(0, last, [&](std::size_t i) { return N(i) > j0; });
    const std::size_t a1 = first_true(a0, last, [&](std::size_t i) { return N(i) > j1 - 1; });
    std::uint32_t* o = out.data();
    std::fill(o + j0 + 1, o + j1, 0u);
    o[j0] = static_cast<std::uint32_t>(a0);
    const std::size_t top = j1 - 1;  // min(., top) only guards memory: N is monotone by construction
    std::size_t i = a0;
    if constexpr (requires(std::uint32_t* n) { N.chunk(i, top, n); }) {
      alignas(64) std::uint32_t n[kLanes];
      for (; i + kLanes <= a1; i += kLanes) {
        N.chunk(i, top, n);
        for (std::size_t k = 0; k < kLanes; ++k) o[n[k]] = static_cast<std::uint32_t>(i + k + 1);
      }
    }
    for (; i < a1; ++i) o[std::min(N(i), top)] = static_cast<std::uint32_t>(i + 1);
    simd::running_max_u32(o + j0, j1 - j0);
  });
}

/// C_i from the block-local prefix sums left by normalize(materialize = false): the affine map and
/// the boundary fix of the materializing passes, per element (the same operations, the same bits).
/// The fix applies to a block's leading particles whose C is below the previous block's last C or
/// equal to the block's offset; later ones are never below the previous C nor equal to the offset
/// (C is nondecreasing within a block and exceeds the offset past its first positive weight).
template <class BlockStats>  // Resampler's (private)
struct UnmaterializedC {
  const double* local;
  const BlockStats* blocks;
  std::size_t block;

  Batch fix(Batch c, const BlockStats& s) const {
    return xsimd::select(c < Batch(s.previous) || c == Batch(s.offset), Batch(s.previous), c);
  }
  Batch at(std::size_t i, Batch local_c) const {
    const BlockStats& s = blocks[i / block];
    const Batch c = affine(Batch(s.scale), local_c, Batch(s.offset));
    return i < block ? c : fix(c, s);
  }
  double operator()(std::size_t i) const { return first_lane(at(i, Batch(local[i]))); }
  /// C_i .. C_{i + kLanes - 1}, all in one block.
  Batch load(std::size_t i) const { return at(i, Batch::load_unaligned(local + i)); }
};

/// C_i as stored by normalize(materialize = true).
struct MaterializedC {
  const double* C;
  double operator()(std::size_t i) const { return C[i]; }
  Batch load(std::size_t i) const { return Batch::load_unaligned(C + i); }
};

/// Systematic: N(i) = #{j in [0, M') : j + U < s_i} = ceil(s_i - U) clamped to [0, M'] with
/// s_i - U = C_i M' / W - U rounded once (one fused multiply-add where the CPU has it, so that the
/// scalar and the vector form, whatever the compiler contracts, agree bit for bit), and M' from
/// `last` on (rounding must not leave the last outputs without an ancestor).
template <class Cumulative>
struct SystematicCount {
  Cumulative C;
  double inv, u, md;
  std::size_t last, m;

  static Batch position(Batch c, double inv, double u) { return affine(c, Batch(inv), Batch(-u)); }
  std::size_t operator()(std::size_t i) const {
    if (i >= last) return m;
    const Batch c = xsimd::min(xsimd::max(xsimd::ceil(position(Batch(C(i)), inv, u)), Batch(0.0)), Batch(md));
    return static_cast<std::size_t>(first_lane(c));
  }
  void chunk(std::size_t i, std::size_t top, std::uint32_t* n) const {
    alignas(64) static constexpr double iota[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
    static_assert(kLanes <= 16);
    const Batch x = xsimd::ceil(position(C.load(i), inv, u));
    const Batch c = xsimd::min(xsimd::max(x, Batch(0.0)), Batch(md));
    const Batch index = Batch(static_cast<double>(i)) + Batch::load_aligned(iota);
    const Batch v = xsimd::min(xsimd::select(index >= Batch(static_cast<double>(last)), Batch(md), c),
                               Batch(static_cast<double>(top)));
    if (simd::store_truncated_u32x8(v, n)) return;
    alignas(64) double t[kLanes];
    v.store_aligned(t);
    for (std::size_t k = 0; k < kLanes; ++k) n[k] = static_cast<std::uint32_t>(t[k]);
  }
};

/// Stratified: T[0] = -inf, T[j + 1] = j + U_j (U_j from stream + output block), T[M' + 1] = +inf.
/// For s_i = C_i M' / W with k = floor(s_i) in [0, M']: the strata below k - 1 lie wholly below s_i,
/// those above k wholly above, so N(i) = (k - 1) + [T[k] < s_i] + [T[k + 1] < s_i]
/// (T[k] = tau_{k-1}, T[k + 1] = tau_k); T[0] < s_i always, so no wrap-around.
struct StratifiedCount {
  const double *C, *T;
  double inv, md;
  std::size_t last, m;
  std::size_t operator()(std::size_t i) const {
    const double s = C[i] * inv;
    const std::size_t k = static_cast<std::size_t>(std::clamp(std::floor(s), 0.0, md));
    const std::size_t c = k + (T[k] < s) + (T[k + 1] < s) - 1;
    return i >= last ? m : c;
  }
};

/// Draws the stratified positions into `positions` (M' + 2 entries); returns N over them.
StratifiedCount stratified_count(std::vector<double>& positions, std::uint64_t seed, std::uint64_t stream,
                                 std::size_t block, const double* C, double inv, std::size_t last, std::size_t m) {
  positions.resize(m + 2);
  double* T = positions.data();
  T[0] = -kInf;
  T[m + 1] = kInf;
  for_each_block(m, block, [&](std::size_t b, std::size_t j0, std::size_t j1) {
    fill_uniform(seed, stream + b, std::span<double>(T + 1 + j0, j1 - j0));
    for (std::size_t j = j0; j < j1; ++j) T[j + 1] += static_cast<double>(j);
  });
  return {C, T, inv, static_cast<double>(m), last, m};
}

/// Ancestors of sorted positions t_j against the prefix sums C: the first i with C_i > t_j (at most
/// `last`), by a merge walk per output block started with a binary search.
void ancestors_from_positions(const double* C, std::size_t last, const double* t, std::span<std::uint32_t> out,
                              std::size_t block) {
  for_each_block(out.size(), block, [&](std::size_t, std::size_t j0, std::size_t j1) {
    std::size_t a = std::min<std::size_t>(std::upper_bound(C, C + last + 1, t[j0]) - C, last);
    for (std::size_t j = j0; j < j1; ++j) {
      while (a < last && C[a] <= t[j]) ++a;
      out[j] = static_cast<std::uint32_t>(a);
    }
  });
}

}  // namespace

}  // namespace bmm::BMM_SIMD_NS

namespace bmm {

using namespace BMM_SIMD_NS;
using Target = BMM_SIMD_NS::Tag;

// The specializations of this file, declared before their first use.
template <>
auto Resampler::normalize<Target>(std::span<const double>, bool, ResamplingSummary&, bool) -> Normalized;
template <>
void Resampler::block_exponentials<Target>(std::span<const double>, bool);
template <>
auto Resampler::unmaterialized_total<Target>(std::size_t, double, ResamplingSummary&) -> Normalized;
template <>
void Resampler::materialize_cumulative<Target>(std::size_t);
template <>
ResamplingSummary Resampler::resample_on<Target>(std::span<const double>, std::uint64_t, std::uint64_t,
                                                 std::span<std::uint32_t>);

// Per block: max, flags, then w = exp(l - block max) and its prefix sums; then, in block order, the
// global max, each block's scale exp(block max - max) and offset; then C_i = scale w-prefix + offset.
// The block-local max keeps each block's exponentials in range without a separate pass for the
// global max; rescaling by exp(block max - max) afterwards is exact up to one rounding.
template <>
auto Resampler::normalize<Target>(std::span<const double> log_weights, bool keep_weights, ResamplingSummary& summary,
                                  bool materialize) -> Normalized {
  const std::size_t n = log_weights.size();
  cumulative_.resize(n);
  if (keep_weights) weights_.resize(n);
  blocks_.resize(block_count(n, options_.block_size));
  block_exponentials<Target>(log_weights, keep_weights);
  const double top = combine_blocks(log_weights, summary);
  if (!materialize) return unmaterialized_total<Target>(n, top, summary);
  materialize_cumulative<Target>(n);
  // W is read back rather than taken from the blocks' running sum, so that it is the last C exactly.
  const double* C = cumulative_.data();
  const double total = C[n - 1];
  summary.log_total_weight = top + std::log(total);
  return {total, static_cast<std::size_t>(std::lower_bound(C, C + n, total) - C)};
}

// Per block: its max and its NaN/+inf and -inf counts, then C = the prefix sums of exp(l - block max)
// (also copied to the weights if kept), the block's total and sum of squares.
template <>
void Resampler::block_exponentials<Target>(std::span<const double> log_weights, bool keep_weights) {
  const std::size_t n = log_weights.size();
  const double* l = log_weights.data();
  double* C = cumulative_.data();
  double* w = keep_weights ? weights_.data() : nullptr;
  for_each_block(n, options_.block_size, [&](std::size_t b, std::size_t i0, std::size_t i1) {
    BlockStats& s = blocks_[b];
    Batch vmax(-kInf), vbad(0.0), vzero(0.0);
    std::size_t i = i0;
    for (; i + kLanes <= i1; i += kLanes) {
      const Batch x = Batch::load_unaligned(l + i);
      vmax = xsimd::max(vmax, x);
      // isnan, not x != x: xsimd's != is an ordered compare, false for NaN on AVX and AVX-512.
      vbad += xsimd::select(xsimd::isnan(x) || (x == Batch(kInf)), Batch(1.0), Batch(0.0));
      vzero += xsimd::select(x == Batch(-kInf), Batch(1.0), Batch(0.0));
    }
    alignas(64) double lanes[kLanes];
    vmax.store_aligned(lanes);
    double top = -kInf;
    for (double v : lanes) top = std::max(top, v);
    double bad = xsimd::hadd(vbad), zero = xsimd::hadd(vzero);
    for (; i < i1; ++i) {
      top = std::max(top, l[i]);
      bad += std::isnan(l[i]) || l[i] == kInf;
      zero += l[i] == -kInf;
    }
    s = BlockStats{};
    s.max = top;
    s.bad = bad > 0;
    s.zero = static_cast<std::size_t>(zero);
    if (s.bad) return;
    if (top == -kInf) {  // every weight of the block is zero: exp(-inf - -inf) would be NaN
      std::fill(C + i0, C + i1, 0.0);
      if (w) std::fill(w + i0, w + i1, 0.0);
      return;
    }
    const Batch shift(top);
    Batch squares(0.0);
    i = i0;
    for (; i + kLanes <= i1; i += kLanes) {
      const Batch e = xsimd::exp(Batch::load_unaligned(l + i) - shift);
      squares += e * e;
      e.store_unaligned(C + i);
    }
    if (i < i1) {  // the same instructions on a padded register: exp(-inf) = 0 in the unused lanes
      const Batch e = xsimd::exp(load_partial(l + i, i1 - i, -kInf) - shift);
      squares += e * e;
      store_partial(e, C + i, i1 - i);
    }
    if (w) std::copy(C + i0, C + i1, w + i0);
    s.total = prefix_sums(C + i0, i1 - i0);
    s.squares = xsimd::hadd(squares);
  });
}

// C left block-local: what materialize_cumulative would leave at each block's end, block by block
// (the last C of a block is boundary-fixed exactly when its whole block is: C is nondecreasing
// within it), and from it W and the last particle that can be chosen.
template <>
auto Resampler::unmaterialized_total<Target>(std::size_t n, double top, ResamplingSummary& summary) -> Normalized {
  const std::size_t block = options_.block_size;
  const double* C = cumulative_.data();
  double previous = -kInf;
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    BlockStats& s = blocks_[b];
    const std::size_t i1 = std::min(n, (b + 1) * block);
    const double c = first_lane(affine(Batch(s.scale), Batch(C[i1 - 1]), Batch(s.offset)));
    s.previous = previous;
    s.last_c = b > 0 && (c < previous || c == s.offset) ? previous : c;
    previous = s.last_c;
  }
  const double total = previous;
  summary.log_total_weight = top + std::log(total);
  std::size_t b = 0;
  while (blocks_[b].last_c < total) ++b;
  const UnmaterializedC<BlockStats> Cb{C, blocks_.data(), block};
  const std::size_t i0 = b * block, i1 = std::min(n, i0 + block);
  return {total, first_true(i0, i1 - 1, [&](std::size_t i) { return Cb(i) >= total; })};
}

// C_i = scale (block-local prefix sum) + offset, then the block boundaries made nondecreasing.
template <>
void Resampler::materialize_cumulative<Target>(std::size_t n) {
  const std::size_t block = options_.block_size;
  double* C = cumulative_.data();
  for_each_block(n, block, [&](std::size_t b, std::size_t i0, std::size_t i1) {
    const BlockStats& s = blocks_[b];
    if (s.scale == 1.0 && s.offset == 0.0) return;  // the first block holding the max: C is final
    const Batch scale(s.scale), offset(s.offset);
    std::size_t i = i0;
    for (; i + kLanes <= i1; i += kLanes) affine(scale, Batch::load_unaligned(C + i), offset).store_unaligned(C + i);
    if (i < i1) store_partial(affine(scale, load_partial(C + i, i1 - i, 0.0), offset), C + i, i1 - i);
  });
  // Within a block C is nondecreasing (one monotone expression per element). Across a boundary the
  // block's last C and the next block's offset are the same sum rounded by two code paths, which may
  // differ by an ulp: the next block's leading zero weights (C exactly its offset) and any value
  // below the previous C are set to the previous C, so C stays nondecreasing and a zero weight keeps
  // an empty interval.
  for (std::size_t b = 1; b < blocks_.size(); ++b) {
    const std::size_t i0 = b * block, i1 = std::min(n, i0 + block);
    const double previous = C[i0 - 1], offset = blocks_[b].offset;
    for (std::size_t i = i0; i < i1 && (C[i] < previous || C[i] == offset); ++i) C[i] = previous;
  }
}

}  // namespace bmm

namespace bmm::BMM_SIMD_NS {
namespace {

/// t_0 <= ... <= t_{n-1}: the order statistics of n i.i.d. U(0, scale), as scale S_{j+1} / S_{n+1}
/// with S_k the sum of k i.i.d. Exp(1) (exponential spacings): O(n), no sort. Output block b of
/// `block` values draws from stream + b, S_{n+1}'s last term from stream + blocks.
void sorted_uniforms(std::uint64_t seed, std::uint64_t stream, std::size_t n, double scale, double* t,
                     std::size_t block, std::vector<double>& sums) {
  const std::size_t blocks = block_count(n, block);
  sums.resize(blocks + 1);
  for_each_block(n, block, [&](std::size_t b, std::size_t j0, std::size_t j1) {
    fill_uniform(seed, stream + b, std::span<double>(t + j0, j1 - j0));
    std::size_t j = j0;
    for (; j + kLanes <= j1; j += kLanes) (-xsimd::log(Batch::load_unaligned(t + j))).store_unaligned(t + j);
    if (j < j1) store_partial(-xsimd::log(load_partial(t + j, j1 - j, 1.0)), t + j, j1 - j);
    sums[b] = prefix_sums(t + j0, j1 - j0);
  });
  double last = 0;
  fill_uniform(seed, stream + blocks, std::span<double>(&last, 1));
  double running = 0;
  for (std::size_t b = 0; b < blocks; ++b) {
    const double s = sums[b];
    sums[b] = running;
    running += s;
  }
  const double factor = scale / (running - std::log(last));
  for_each_block(n, block, [&](std::size_t b, std::size_t j0, std::size_t j1) {
    const double offset = sums[b];
    for (std::size_t j = j0; j < j1; ++j) t[j] = (t[j] + offset) * factor;
  });
}

}  // namespace
}  // namespace bmm::BMM_SIMD_NS

namespace bmm {

// Longer than a screen for a reason: the residual case stays inline (as a member function of its own
// its per-element loop compiles to slower code).
template <>
ResamplingSummary Resampler::resample_on<Target>(std::span<const double> log_weights, std::uint64_t seed,
                                                 std::uint64_t stream, std::span<std::uint32_t> ancestors) {
  const std::size_t n = log_weights.size(), m = ancestors.size();
  if (n == 0) throw std::invalid_argument("resample: no particles (log_weights is empty)");
  if (m == 0) throw std::invalid_argument("resample: no offspring requested (ancestors is empty)");
  if (n > kMaxIndex)
    throw std::invalid_argument("resample: " + std::to_string(n) +
                                " particles; at most 2^32 - 1 fit the 32-bit ancestor indices");
  if (m > kMaxIndex)
    throw std::invalid_argument("resample: " + std::to_string(m) + " offspring; at most 2^32 - 1 are supported");

  const ResamplingScheme scheme = options_.scheme;
  const std::size_t block = options_.block_size;
  ResamplingSummary summary;
  summary.scheme = scheme;
  summary.particles = n;
  summary.offspring = m;
  const Normalized norm = normalize<Target>(log_weights, scheme == ResamplingScheme::residual, summary);
  const double* C = cumulative_.data();
  const std::size_t last = norm.last;
  const double inv = static_cast<double>(m) / norm.total;  // s_i = C_i * inv: positions in output units
  const double md = static_cast<double>(m);

  switch (scheme) {
    case ResamplingScheme::systematic: {
      double u = 0;
      fill_uniform(seed, stream, std::span<double>(&u, 1));
      ancestors_from_counts(SystematicCount<MaterializedC>{{C}, inv, u, md, last, m}, last, ancestors, block);
      break;
    }
    case ResamplingScheme::stratified:
      ancestors_from_counts(stratified_count(positions_, seed, stream, block, C, inv, last, m), last, ancestors, block);
      break;
    case ResamplingScheme::multinomial: {
      positions_.resize(m + 2);
      sorted_uniforms(seed, stream, m, norm.total, positions_.data(), block, block_sums_);
      ancestors_from_positions(C, last, positions_.data(), ancestors, block);
      break;
    }
    case ResamplingScheme::residual: {
      // Copies floor(s), residual r = s - floor(s) of s = M' w_i / W, per block; the residual prefix
      // sums replace the weights in place.
      counts_.resize(n);
      double* R = weights_.data();
      std::uint32_t* copies = counts_.data();
      for_each_block(n, block, [&](std::size_t b, std::size_t i0, std::size_t i1) {
        BlockStats& s = blocks_[b];
        double carry = 0;
        std::uint64_t sum = 0;
        for (std::size_t i = i0; i < i1; ++i) {
          const double x = s.scale * R[i] * inv;
          const double f = std::min(std::floor(x), md);
          copies[i] = static_cast<std::uint32_t>(f);
          sum += copies[i];
          carry += x - f;
          R[i] = carry;
        }
        s.total = carry;
        s.zero = sum;  // reused: the block's deterministic copies
      });
      std::uint64_t deterministic = 0;
      double running = 0;
      for (BlockStats& s : blocks_) {
        deterministic += s.zero;
        s.offset = running;
        running += s.total;
      }
      // sum floor(s_i) <= sum s_i = M' (1 + O(M eps)): more than M' only if M M' exceeds ~4e15;
      // then take copies from the most copied particles.
      while (deterministic > m) {
        --*std::max_element(copies, copies + n);
        --deterministic;
      }
      const std::size_t draws = m - deterministic;
      summary.residual_draws = draws;
      if (draws > 0) {
        for_each_block(n, block, [&](std::size_t b, std::size_t i0, std::size_t i1) {
          const double offset = blocks_[b].offset;
          for (std::size_t i = i0; i < i1; ++i) R[i] += offset;
        });
        const double total = R[n - 1];
        const std::size_t last_r = std::lower_bound(R, R + n, total) - R;
        positions_.resize(m + 2);
        sorted_uniforms(seed, stream, draws, total, positions_.data(), block, block_sums_);
        // The residual draws' ancestors go to the front of the output, are counted, then overwritten.
        ancestors_from_positions(R, last_r, positions_.data(), ancestors.first(draws), block);
        for (std::size_t j = 0; j < draws; ++j) ++copies[ancestors[j]];
      }
      std::uint32_t running_count = 0;
      for (std::size_t i = 0; i < n; ++i) copies[i] = running_count += copies[i];
      ancestors_from_counts([=](std::size_t i) -> std::size_t { return copies[i]; }, n - 1, ancestors, block);
      break;
    }
  }
  return summary;
}

}  // namespace bmm

namespace bmm::BMM_SIMD_NS {
namespace {

/// counts[i] = N(i) - N(i - 1) (N(-1) = 0) per particle block, and distinct[b] = the block's
/// particles with a nonzero count; N(i) = m from `last` on. Count::chunk, where present, gives
/// kLanes values of N at once (with top = m: no clamping beyond N's own).
template <class Count>
void counts_from_cumulative(const Count& N, std::size_t n, std::size_t m, std::span<std::uint32_t> counts,
                            std::size_t* distinct, std::size_t block) {
  for_each_block(n, block, [&](std::size_t b, std::size_t i0, std::size_t i1) {
    std::uint32_t* c = counts.data();
    std::uint32_t previous = i0 == 0 ? 0u : static_cast<std::uint32_t>(N(i0 - 1));
    std::size_t i = i0, k = 0;
    if constexpr (requires(std::uint32_t* v) { N.chunk(i, m, v); }) {
      alignas(64) std::uint32_t v[kLanes];
      if constexpr (kLanes == 8)
        k += simd::adjacent_differences_u32x8([&](std::size_t at, std::uint32_t* out) { N.chunk(at, m, out); }, i, i1, c,
                                              previous, v);
      for (; i + kLanes <= i1; i += kLanes) {
        N.chunk(i, m, v);
        for (std::size_t l = 0; l < kLanes; ++l) {
          c[i + l] = v[l] - previous;
          k += v[l] != previous;
          previous = v[l];
        }
      }
    }
    for (; i < i1; ++i) {
      const auto v = static_cast<std::uint32_t>(N(i));
      c[i] = v - previous;
      k += v != previous;
      previous = v;
    }
    distinct[b] = k;
  });
}

}  // namespace
}  // namespace bmm::BMM_SIMD_NS

namespace bmm {

template <>
ResamplingSummary Resampler::offspring_counts_on<Target>(std::span<const double> log_weights, std::uint64_t seed,
                                                         std::uint64_t stream, std::size_t offspring,
                                                         std::span<std::uint32_t> counts) {
  const std::size_t n = log_weights.size(), m = offspring;
  if (counts.size() != n)
    throw std::invalid_argument("resample: " + std::to_string(counts.size()) + " counts for " + std::to_string(n) +
                                " particles (expected one per particle)");
  const ResamplingScheme scheme = options_.scheme;
  if (scheme == ResamplingScheme::multinomial || scheme == ResamplingScheme::residual) {
    if (m > kMaxIndex)
      throw std::invalid_argument("resample: " + std::to_string(m) + " offspring; at most 2^32 - 1 are supported");
    ancestors_.resize(m);
    ResamplingSummary summary = resample_on<Target>(log_weights, seed, stream, ancestors_);
    std::fill(counts.begin(), counts.end(), 0u);
    for (const std::uint32_t a : ancestors_) ++counts[a];  // ascending: one sequential pass
    const std::size_t block = options_.block_size;
    distinct_.resize(block_count(n, block));
    for (std::size_t b = 0; b < distinct_.size(); ++b) {
      const std::size_t i1 = std::min(n, (b + 1) * block);
      std::size_t k = 0;
      for (std::size_t i = b * block; i < i1; ++i) k += counts[i] > 0;
      distinct_[b] = k;
      summary.distinct += k;
    }
    return summary;
  }
  if (n == 0) throw std::invalid_argument("resample: no particles (log_weights is empty)");
  if (m == 0) throw std::invalid_argument("resample: no offspring requested (offspring = 0)");
  if (n > kMaxIndex)
    throw std::invalid_argument("resample: " + std::to_string(n) +
                                " particles; at most 2^32 - 1 fit the 32-bit ancestor indices");
  if (m > kMaxIndex)
    throw std::invalid_argument("resample: " + std::to_string(m) + " offspring; at most 2^32 - 1 are supported");
  const std::size_t block = options_.block_size;
  ResamplingSummary summary;
  summary.scheme = scheme;
  summary.particles = n;
  summary.offspring = m;
  // Systematic counts read C once, so they compute it from the block-local sums (one pass fewer).
  const Normalized norm = normalize<Target>(log_weights, false, summary, scheme != ResamplingScheme::systematic);
  const double* C = cumulative_.data();
  const std::size_t last = norm.last;
  const double inv = static_cast<double>(m) / norm.total;
  const double md = static_cast<double>(m);
  distinct_.resize(block_count(n, block));
  if (scheme == ResamplingScheme::systematic) {
    double u = 0;
    fill_uniform(seed, stream, std::span<double>(&u, 1));
    counts_from_cumulative(SystematicCount<UnmaterializedC<BlockStats>>{{C, blocks_.data(), block}, inv, u, md, last, m}, n, m,
                           counts, distinct_.data(), block);
  } else {
    counts_from_cumulative(stratified_count(positions_, seed, stream, block, C, inv, last, m), n, m, counts,
                           distinct_.data(), block);
  }
  for (const std::size_t k : distinct_) summary.distinct += k;
  return summary;
}

}  // namespace bmm
