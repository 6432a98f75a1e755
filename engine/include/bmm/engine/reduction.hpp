#pragma once
// Mixture reduction: the pluggable second stage of multiply & reduce (paper II.C.1). The product of a
// prior with N components and a measurement with M components has N x M (eq. 13); a reducer brings
// it back to at most n_max components.
//
// One interface, MixtureReducer, two implementations:
//
// RunnallsReducer — Runnalls' greedy merge, adapted to Binghams (paper eq. 14). Merging components
//   i and j replaces them by one of weight w_i + w_j whose scatter matrix is the weighted mean
//       S_ij = (w_i S_i + w_j S_j) / (w_i + w_j),        S = E[x x^T] = V diag(m) V^T,
//   fitted exactly (B_ij = fit_bingham(S_ij): the moment match; scatter matrices are sign-free, so no
//   alignment of q and -q is needed). The pair merged next is the one of least cost
//       B(i, j) = w_i KL(B_i || B_ij) + w_j KL(B_j || B_ij)                               (eq. 14)
//               = (w_i + w_j) H(B_ij) - w_i H(B_i) - w_j H(B_j),   H = log F - sum_k k_k m_k,
//   Runnalls' upper bound on KL(mixture before || mixture after) for that merge. Why the second form
//   holds for any K_ij in the eigenbasis of S_ij (so also when the fit clamps a concentration): with
//   A the parameter matrix, sum_l w_l tr(A_ij S_l) = (w_i + w_j) tr(A_ij S_ij), hence the weighted KL
//   sum is (w_i + w_j) [log F(K_ij) - sum_k k_ij,k m_ij,k] - w_i H_i - w_j H_j, m_ij the eigenvalues
//   of S_ij, and the bracket is H(B_ij) when the fit matches the moments. Only the eigenvalues of
//   S_ij and the concentration solve are needed for a cost; the eigenvectors only for an actual merge.
//   Merges repeat until at most n_max components remain.
//
//   Lazy evaluation (the result is that of the full greedy, which evaluates every pair): each live
//   pair carries a key that is a lower bound on its cost until the exact cost is computed; each row
//   of the n x n key table keeps its least partner (found from lower bounds on the least key of
//   each block of 32 columns, refreshed only where a search looks), so the least pair in the order
//   (key, lower slot, higher slot) is a scan of the n row minima (SIMD, most rejected by key
//   alone; the tables shrink to the live slots, renumbered in order, whenever half have died);
//   a bound in front is refined (to the next bound, then to the exact cost); an exact cost
//   in front is no larger than any other key, hence than any other cost, and the tie order is the
//   full greedy's: that pair is merged. Why the bounds hold: with G(S) the maximum entropy over
//   densities on S^3 of scatter S
//   (concave in S; a Bingham's entropy is G of its own scatter) and phi >= G(S_ij) (Gibbs' inequality,
//   for any K), the cost is at least W [G(S_ij) - pi G(S_i) - (1 - pi) G(S_j)] (W = w_i + w_j,
//   pi = w_i / W), a Jensen gap of the concave g(t) = G((1 - t) S_j + t S_i). Three lower bounds:
//   - curvature: -g''(t) = <D, Cov_t^-1 D> >= 2 <D, E> - Var_t(x^T E x) for any E, D = S_i - S_j,
//     Cov_t the covariance of x x^T under the maximum-entropy Bingham at S(t); with E = alpha D and
//     Var_t(x^T E x) <= tr(N^T N S(t)) (N = E - c I + J, J antisymmetric, chosen with N u = 0 for
//     a unit u near the mode: Cauchy-Schwarz), the Green's function of [0, 1] gives
//         cost >= W pi (1 - pi) |D|_F^4 / (2 tr(N^T N S(tbar))),   tbar = (1 + pi) / 3.
//     Computed for every pair, one component against a SIMD register of partners at once (8 with
//     AVX-512). Tight when the pair differs in its modes, loose (by ~1/|k|) when it differs only
//     in shape.
//   - Jensen-Shannon: G(S_ij) >= H((w_i B_i + w_j B_j) / W) (that mixture has scatter S_ij), so the
//     cost >= W JS_pi(B_i, B_j) >= W [h(pi) - 2 ln 2 sqrt(pi (1 - pi)) BC], h the binary entropy and
//     BC = Int sqrt(B_i B_j) = F((A_i + A_j) / 2) / sqrt(F_i F_j) (binary entropy <= 2 ln 2
//     sqrt(p (1 - p))). One eigenvalue problem and one log F: only for pairs that reach the front.
//   - after a merge of X and Y (cost c_XY) into N, for every other Z:
//         cost(N, Z) >= max(cost(X, Z), cost(Y, Z)) - c_XY,
//     because the three-way cost Phi(XYZ) - Phi(X) - Phi(Y) - Phi(Z) (Phi = W G(S)) equals
//     c_XY + cost(N, Z) and also cost(X, Z) + [a non-negative merge cost]. Free; it keeps most of
//     the ~n costs per merge from ever being computed.
//   Each bound is lowered by a margin W (1e-8 (1 + |H_i| + |H_j|) + 1e-13 (|k1_i| + |k1_j|)) for
//   rounding, the fit's moment residual (the merged component's own scatter differs from S_ij by
//   ~1e-11 relative) and Gibbs' inequality being exact only at a converged fit; an exact cost whose
//   fit ended at min_kappa is not used in the merge bound. tests/test_reduction_lazy.cpp checks the
//   bounds against exact costs and numeric integrals, and the result against a plain O(n^3) greedy,
//   bit for bit. Refinements are done in batches (the first up to 16 rows' least pairs before the
//   first exact cost), level by level: the 4 x 4 eigenvalue problems of a level by the Jacobi
//   kernel of bmm/kernels/symmetric_eigen.hpp, a SIMD register of matrices at a time (each lane's
//   result depends on its own matrix only: the same bits as alone, which is what merge_cost
//   computes), the concentration fits serially (a level has a few, at most 16: too little work to
//   hand to another thread); which pairs are refined depends on the keys alone, so the result and
//   the counts do not depend on the thread count. bench/README.md (bench_engine_stages) has the numbers
//   of exact costs and bounds this evaluates instead of every pair's cost, and the times.
//   The merge costs telescope: their sum is sum_c W_c H(B_c) - sum_l w_l H(B_l) over the final
//   components c and the input components l, which equals sum_l w_l KL(B_l || B_c(l)) when every B_c
//   is the moment match of the inputs merged into it, and then bounds KL(input || output) by joint
//   convexity of the KL divergence.
//
// PruningReducer — keep the n_max heaviest components (ties: lower index first), drop the rest and
//   renormalize. No fit, no cost table: O(n log n). With W the kept weight, the pruned mixture p'
//   satisfies p >= W p' everywhere, so KL(p' || p) <= -log W (reported as the cost). Preferable when
//   the dropped mass is negligible — products of well-separated hypotheses, where most of the N x M
//   pairs carry tiny integrals — or when the reduction must cost microseconds; Runnalls' merge is
//   preferable when components overlap (merging keeps their mass and spread; pruning loses the mass
//   and can drop a hypothesis whose weight is spread over many small components).
//
// Both: a mixture with at most n_max components is returned unchanged (PruningOptions::min_weight > 0
// is the one exception, see there); components of weight exactly 0 (weights() as doubles: also
// weights that underflowed) are removed first, at no cost (Runnalls: also those below
// RunnallsOptions::negligible_weight, see there); uniform components (K = 0) and great
// circles (some k_i = 0) are ordinary components; n_max >= 1. The reducers own their work space: one
// object reduces many mixtures without reallocating it once it has seen the largest. The result is
// the same, bit for bit, on any thread count (TBB runs in the caller's task_arena).
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/fit.hpp"
#include "bmm/models/mixture.hpp"

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace bmm {

/// What the last reduce() did.
struct ReductionSummary {
  /// The reducer's name ("runnalls" or "pruning"); a static string.
  const char* reducer = "";
  std::size_t input_components = 0;
  std::size_t output_components = 0;
  /// Pairwise merges (Runnalls).
  std::size_t merges = 0;
  /// Components dropped without merging: zero weights (both), negligible weights (Runnalls), the
  /// lightest (pruning).
  std::size_t removed = 0;
  /// Their total weight, as a share of the input (before renormalization).
  double removed_weight = 0;
  /// Exact pair costs evaluated (Runnalls: each one eigenvalue problem and one concentration solve).
  std::size_t cost_evaluations = 0;
  /// Runnalls: lower bounds evaluated instead (curvature bounds of every pair, Jensen-Shannon
  /// bounds of those that reached the top; the free bounds after merges are not counted).
  std::size_t bound_evaluations = 0;
  /// Runnalls: the sum of the merge costs, a bound on KL(input || output) (see the top of the
  /// file). Pruning: -log(kept weight), a bound on KL(output || input). 0 if nothing was done.
  double total_cost = 0;
  /// Runnalls: the cost of the last merge (the largest bound of eq. 14 paid in one step, usually);
  /// pruning: as total_cost.
  double final_cost = 0;
};

/// The interface every reducer implements: the M+R filter's reduction stage (a user's reducer is
/// injected through MultiplyReduceStages). An implementation overrides reduce_components() (the
/// validation, the summary's counts and the assignment's storage are done here), name(), and
/// reserve() if it has work space. The filter calls it from inside its oneTBB arena, one call at a
/// time. A reducer that throws must leave its input untouched (the filter then keeps its state).
class MixtureReducer {
 public:
  /// assignment()[l] for an input component that was removed rather than merged.
  static constexpr std::uint32_t kRemoved = std::numeric_limits<std::uint32_t>::max();

  virtual ~MixtureReducer() = default;

  /// At most n_max components approximating `mixture`, written into `out` (its storage reused):
  /// weights sum to 1. Throws std::invalid_argument for an empty mixture, n_max = 0, more than
  /// 2^32 - 2 components, or `out` being `mixture`. Once the reducer and `out` have seen a mixture
  /// of this size (or reserve() was called with it and `out` reserved it), no heap allocation.
  void reduce(const BinghamMixture& mixture, std::size_t n_max, BinghamMixture& out);
  /// The same, returning a new mixture (allocates it).
  BinghamMixture reduce(const BinghamMixture& mixture, std::size_t n_max);
  /// Work space for mixtures of up to `max_components` components, so that reducing them does not
  /// allocate (the output mixture is the caller's: BinghamMixture::reserve). The M+R filter calls it
  /// before a step whose product is larger than any before. An override reserves its own work space
  /// and calls MixtureReducer::reserve (the assignment's storage).
  virtual void reserve(std::size_t max_components);

  /// What the last reduce() did (all zero before the first).
  const ReductionSummary& summary() const { return summary_; }
  /// For each input component of the last reduce(), the index of the output component it went into
  /// (kept or merged), or kRemoved.
  std::span<const std::uint32_t> assignment() const { return assignment_; }
  /// "runnalls" or "pruning".
  virtual const char* name() const = 0;

 protected:
  /// The reduction proper, into `out` (not `mixture`): `mixture` is non-empty, n_max >= 1,
  /// `assignment` has one entry per input component (all kRemoved), `summary` has its counts zero
  /// and reducer/input_components set.
  virtual void reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary& summary,
                                 std::span<std::uint32_t> assignment, BinghamMixture& out) = 0;

 private:
  ReductionSummary summary_;
  std::vector<std::uint32_t> assignment_;
};

// --- Runnalls ----------------------------------------------------------------------------------

/// The moment-matched merge of two weighted components: fit_bingham((w_i S_i + w_j S_j) / (w_i + w_j)).
/// Weights finite, >= 0, positive sum (std::invalid_argument otherwise).
Bingham merge_components(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j,
                         const FitOptions& fit = {});

/// Runnalls' merge cost (eq. 14) of that merge, in closed form:
///   (w_i + w_j) [log F(K_ij) - sum_k k_ij,k m_ij,k] - w_i H(B_i) - w_j H(B_j)
/// = w_i KL(B_i || B_ij) + w_j KL(B_j || B_ij),  B_ij = merge_components(w_i, b_i, w_j, b_j, fit).
/// Rounding can make an exact zero come out as -1e-16 or so; it is clamped at 0. Same validation.
double merge_cost(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j,
                  const FitOptions& fit = {});

namespace detail {
/// The lower bounds on merge_cost(w_i, b_i, w_j, b_j) that RunnallsReducer uses (see the top of the
/// file), before its rounding margin; exposed for the tests.
double runnalls_curvature_bound(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j);
double runnalls_jensen_shannon_bound(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j);
/// Ascending eigenvalues of a symmetric 4 x 4 matrix (the cyclic Jacobi kernel of
/// bmm/kernels/symmetric_eigen.hpp), as the pair costs use them.
Eigen::Vector4d symmetric_eigenvalues_4x4(const Eigen::Matrix4d& M);
}  // namespace detail

struct RunnallsOptions {
  /// Components lighter than this share of the heaviest are removed before merging, lightest first,
  /// as long as more than n_max components remain (never below n_max). Removing them changes the
  /// input by their total weight delta (< n x negligible_weight of the heaviest; KL(output || input)
  /// of the removal <= -log(1 - delta), reported in removed_weight), while the full greedy would
  /// spend most of its work ordering their merges: each costs ~w_l KL, far below the merges that
  /// shape the result, yet they are most of the pairs in a product of mixtures (eq. 13 weights span
  /// ten to hundreds of decades). The default 1e-9 bounds that change of the input by n x 1e-9 of
  /// the heaviest weight; bench/README.md (bench_engine_stages) compares it with the full greedy
  /// (0). 0 = the full greedy over every component of positive weight. In [0, 1).
  double negligible_weight = 1e-9;
  /// The moment-match fit. min_kappa defaults to the normalizer's limit (-1e12) rather than
  /// FitOptions' -1e5, so that merging peaked components (|k| > 1e5, allowed by Bingham) does not
  /// flatten them.
  FitOptions fit{.min_kappa = kMinConcentration};
  /// Curvature bounds per TBB task after a merge (each is a few SIMD operations): a merged component
  /// with at most this many partners gets its new row of bounds on the calling thread. >= 1.
  std::size_t grain_size = 2048;

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class RunnallsReducer final : public MixtureReducer {
 public:
  /// Validates `options` (std::invalid_argument with the reason).
  explicit RunnallsReducer(const RunnallsOptions& options = {});
  ~RunnallsReducer() override;
  RunnallsReducer(RunnallsReducer&&) noexcept;
  RunnallsReducer& operator=(RunnallsReducer&&) noexcept;

  const char* name() const override { return "runnalls"; }
  const RunnallsOptions& options() const { return options_; }
  void reserve(std::size_t max_components) override;

 private:
  void reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary& summary,
                         std::span<std::uint32_t> assignment, BinghamMixture& out) override;
  struct Workspace;
  RunnallsOptions options_;
  std::unique_ptr<Workspace> work_;
};

// --- Pruning -----------------------------------------------------------------------------------

struct PruningOptions {
  /// Also drop components whose weight is below this share of the total, even when the mixture
  /// already fits in n_max (the heaviest component is always kept). The default 0 drops only what
  /// the size bound requires, so a mixture of at most n_max components comes back unchanged.
  /// In [0, 1).
  double min_weight = 0;

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class PruningReducer final : public MixtureReducer {
 public:
  /// Validates `options` (std::invalid_argument with the reason).
  explicit PruningReducer(const PruningOptions& options = {});

  const char* name() const override { return "pruning"; }
  const PruningOptions& options() const { return options_; }
  void reserve(std::size_t max_components) override;

 private:
  void reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary& summary,
                         std::span<std::uint32_t> assignment, BinghamMixture& out) override;
  PruningOptions options_;
  std::vector<std::uint32_t> order_;  // reused: component indices by decreasing weight
  std::vector<double> weights_;       // reused: the kept weights
  std::vector<Bingham> components_;   // reused: the kept components
};

// --- Choosing one by value -----------------------------------------------------------------------

enum class ReductionMethod { runnalls, pruning };

struct ReductionOptions {
  ReductionMethod method = ReductionMethod::runnalls;
  RunnallsOptions runnalls{};
  PruningOptions pruning{};

  /// Empty if valid (the chosen method's options), otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// The reducer `options.method` names, with its options (validated: std::invalid_argument).
std::unique_ptr<MixtureReducer> make_reducer(const ReductionOptions& options = {});

}  // namespace bmm
