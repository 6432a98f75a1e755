#pragma once
// Resampling: the SMC filter's selection step (paper II.C.2: "drawing samples from the weighted set
// with replacement and proportional to the weights").
//
// Input: log-weights l_i of M particles (finite or -inf for weight zero; any offset). They are
// normalized with a max shift, w_i = exp(l_i - max_l), so weights far below the double range keep
// their ratios. Output: M' ancestor indices a_j, in ascending order, each particle i chosen with
// expected count E[N_i] = M' w_i / sum_k w_k. With C_i = w_0 + ... + w_i (prefix sums in double),
// W = C_{M-1}, the unit Delta = W / M' and the scaled position s_i = C_i / Delta, output j descends
// from the first i with C_i > t_j for its position t_j:
//   systematic  (default)  t_j = (j + U) Delta, one U ~ U(0, 1) for all j. N_i is floor(M' w_i / W)
//                          or its ceiling: the lowest-variance scheme, one random number per call.
//   stratified             t_j = (j + U_j) Delta, U_j i.i.d.: one draw in each stratum; with
//                          s = M' w_i / W, floor(s) - 1 <= N_i <= floor(s) + 1 and
//                          Var N_i = sum_k f_k (1 - f_k) over the strata k that i's interval covers a
//                          fraction f_k of (at most two partly: <= 1/2).
//   multinomial            t_j = the order statistics of M' i.i.d. U(0, W) (exponential spacings:
//                          t_j = W S_{j+1} / S_{M'+1}, S_k a sum of k i.i.d. Exp(1)): N ~ Mult(M', w/W).
//   residual               floor(M' w_i / W) copies of each particle, then the remaining
//                          R = M' - sum floor(.) outputs multinomially on the residuals
//                          M' w_i / W - floor(M' w_i / W) (Liu & Chen 1998).
// Systematic and stratified compute, for each particle, the number of outputs below its position,
// N(i) = #{j : t_j < C_i} (systematic: ceil(s_i - U) clamped to [0, M']; stratified: two look-ups
// around floor(s_i)), and fill the outputs without a data-dependent branch: out[N(i-1)] = i for
// each i in order (a later i with the same N overwrites an earlier one that had no offspring), then
// a running maximum fills the outputs of particles with several offspring. Multinomial and the
// residual draws walk the sorted positions against C (a merge). Particles of weight 0 (l = -inf, or
// exp(l - max) below the double range) are never chosen.
//
// Determinism: the work is cut into fixed blocks of block_size particles (prefix sums: block sums
// combined in block order) and block_size outputs (ancestors; one binary search per block for its
// first ancestor), TBB-parallel in the caller's task_arena (one thread works). Random numbers come
// from the PCG streams of `seed`: systematic uses stream `stream` for its U; stratified and
// multinomial give output block b stream `stream + b` (multinomial: and stream + blocks for
// S_{M'+1}'s last term); residual the same for its R draws. The ancestors depend on (log-weights, M',
// seed, stream, options) only — bit-identical on any thread count.
//
// A Resampler owns its scratch buffers and reuses them: after the first call for the largest M, M'
// (or reserve()) a call allocates nothing. One Resampler serves one caller at a time. The free
// function resample() builds a Resampler per call.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace bmm {

enum class ResamplingScheme { systematic, multinomial, stratified, residual };

/// "systematic", "multinomial", "stratified" or "residual".
const char* to_string(ResamplingScheme scheme);

struct ResamplingOptions {
  ResamplingScheme scheme = ResamplingScheme::systematic;
  /// Particles per block of the prefix sums and outputs per block of the ancestor search (and per
  /// random stream): 4096 doubles fill 32 KB, an L1 cache, and give 100k particles 25 tasks for two
  /// threads to share. Changing it changes the rounding of the sums and the random streams, hence
  /// the result for a seed. In [64, 2^24].
  std::size_t block_size = 4096;

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// What a resampling call saw and did.
struct ResamplingSummary {
  ResamplingScheme scheme = ResamplingScheme::systematic;
  std::size_t particles = 0;   ///< M
  std::size_t offspring = 0;   ///< M'
  std::size_t zero_weight = 0; ///< particles with l = -inf
  /// (sum w)^2 / sum w^2 of the input weights, in [1, M]: the effective sample size.
  double effective_sample_size = 0;
  /// log sum_i exp(l_i) (the log of the unnormalized total weight; a likelihood increment when the
  /// l_i are log-likelihoods of equally weighted particles, minus log M).
  double log_total_weight = 0;
  /// Residual: outputs drawn multinomially (R); 0 for the other schemes.
  std::size_t residual_draws = 0;
  /// offspring_counts(): the particles with at least one copy (the distinct ancestors); 0 from
  /// resample().
  std::size_t distinct = 0;
};

class Resampler {
 public:
  /// Validates `options` (std::invalid_argument with the reason).
  explicit Resampler(const ResamplingOptions& options = {});

  /// Allocates and writes the scratch for up to `particles` inputs and `offspring` outputs now, so
  /// that calls within those sizes allocate nothing and touch no fresh page.
  void reserve(std::size_t particles, std::size_t offspring);

  /// Writes ancestors.size() ancestor indices (ascending) into `ancestors`. Throws
  /// std::invalid_argument naming the problem for: no particles, no outputs, more than 2^32 - 1
  /// particles, a NaN or +inf log-weight (the first one), or every log-weight -inf.
  ResamplingSummary resample(std::span<const double> log_weights, std::uint64_t seed, std::uint64_t stream,
                             std::span<std::uint32_t> ancestors);

  /// The same draw as resample() with `offspring` outputs, given as each particle's number of
  /// copies: counts[i] = #{j : ancestors[j] = i} (counts.size() = log_weights.size(), sum =
  /// offspring), bit-identical to counting resample()'s ancestors. Systematic and stratified compute
  /// them directly, N(i) - N(i - 1), one vectorized pass with no scatter and no ancestor array;
  /// multinomial and residual count their ancestors (the residual scheme's own copies). For a
  /// caller that needs the distinct ancestors and their multiplicities (the SMC filter's fit), not
  /// the offspring in order. Throws as resample(), and when counts.size() != log_weights.size().
  ResamplingSummary offspring_counts(std::span<const double> log_weights, std::uint64_t seed, std::uint64_t stream,
                                     std::size_t offspring, std::span<std::uint32_t> counts);

  /// After offspring_counts(): per block of options().block_size particles (the last one partial),
  /// how many have at least one copy; they sum to the summary's `distinct`. What a caller that
  /// compacts the copied particles block by block needs for the blocks' output offsets, counted in
  /// the pass that writes the counts instead of a second pass over them.
  std::span<const std::size_t> distinct_per_block() const { return distinct_; }

  const ResamplingOptions& options() const { return options_; }

 private:
  struct BlockStats {
    double max = 0;     // block max of l
    double total = 0;   // block sum of exp(l - max)
    double squares = 0; // block sum of exp(2 (l - max))
    double scale = 0;   // exp(max - global max)
    double offset = 0;  // sum of the scaled totals of the earlier blocks
    double previous = 0;  // unmaterialized C: the previous block's last C (-inf for block 0)
    double last_c = 0;    // unmaterialized C: this block's last C
    std::size_t zero = 0;
    bool bad = false;   // a NaN or +inf in the block
  };
  struct Normalized {
    double total;             // W = C_{M-1}
    std::size_t last;         // first i with C_i = W: the last particle that can be chosen
  };
  // The SIMD work is compiled once per SIMD target (resampling_simd.cpp): Target is the library's
  // tag type of one target, and resample() and offspring_counts() forward to the one in use.
  template <class Target>
  ResamplingSummary resample_on(std::span<const double> log_weights, std::uint64_t seed, std::uint64_t stream,
                                std::span<std::uint32_t> ancestors);
  template <class Target>
  ResamplingSummary offspring_counts_on(std::span<const double> log_weights, std::uint64_t seed, std::uint64_t stream,
                                        std::size_t offspring, std::span<std::uint32_t> counts);
  /// materialize = false leaves C_i as the block-local prefix sums, with what is needed to finish
  /// them per element in the block stats (the systematic counts: one pass over C fewer).
  template <class Target>
  Normalized normalize(std::span<const double> log_weights, bool keep_weights, ResamplingSummary& summary,
                       bool materialize = true);
  // normalize()'s passes, in order.
  template <class Target>
  void block_exponentials(std::span<const double> log_weights, bool keep_weights);
  double combine_blocks(std::span<const double> log_weights, ResamplingSummary& summary);
  template <class Target>
  Normalized unmaterialized_total(std::size_t n, double top, ResamplingSummary& summary);
  template <class Target>
  void materialize_cumulative(std::size_t n);

  ResamplingOptions options_;
  std::vector<double> cumulative_;  // C_i (M)
  std::vector<double> weights_;     // residual: scaled weights, then residual prefix sums (M)
  std::vector<double> positions_;   // stratified: j + U_j with sentinels; multinomial/residual: t_j (M' + 2)
  std::vector<std::uint32_t> counts_;  // residual: copies per particle, then their prefix sums (M)
  std::vector<BlockStats> blocks_;
  std::vector<std::uint32_t> ancestors_;  // offspring_counts of multinomial/residual (M')
  std::vector<double> block_sums_;  // multinomial/residual: per-block sums of exponentials
  std::vector<std::size_t> distinct_;  // offspring_counts: particles with a copy, per block
};

/// One call with a temporary Resampler (allocates its scratch).
ResamplingSummary resample(std::span<const double> log_weights, std::uint64_t seed, std::uint64_t stream,
                           std::span<std::uint32_t> ancestors, const ResamplingOptions& options = {});

}  // namespace bmm
