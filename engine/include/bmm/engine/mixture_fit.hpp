#pragma once
// Fitting a Bingham mixture (paper eq. 5) to quaternion samples: the pluggable stage of the SMC
// filter that turns the resampled posterior particles into a mixture (paper II.C.2, "a Bingham
// mixture is fitted to the posterior sample set using the method described in [6]").
//
// One interface, MixtureFitter, two implementations:
//
// SampleConsensusFitter — Glover's greedy sample consensus (the paper's [6]; bingham_cluster /
//   bingham_fit_mlesac of his bingham library). With p0 = 1 / (2 pi^2) the uniform density on S^3
//   and the floor tau = log p0 + inlier_log_margin, each round, on the samples not yet explained:
//     1. on a stratified random subset of scoring_samples of the remaining samples, trials_per_round
//        times: fit a Bingham B_t (exact ML fit, fit.hpp) to a random subset of the samples (a seed
//        and its neighbours) and score it by the floored log-likelihood (MLESAC) at the level
//        tau_s = log p0 + score_log_margin,
//            score(B_t) = sum_j w_j max(0, log B_t(x_j) - tau_s)
//        (= sum_j w_j max(log B_t(x_j), tau_s) up to a constant: Glover's score, his tau_s = log p0);
//     2. refine the best `finalists` candidates on the scoring subset (refit on their inliers until
//        the inlier set stops changing), score them again and keep the best;
//     3. classify every remaining sample with it and refit (exact ML fit) on the inliers; the
//        component's weight is the inliers' share of the total sample weight; remove them;
//   until max_components, too few samples left, or the round's component fails the acceptance
//   tests (min_weight, min_contrast). A component must also be supported by min_inliers effective
//   distinct samples, n_eff = (sum_inliers w)^2 / sum_inliers w^2 (Kish), weights = multiplicities:
//   one that is not (a heavy sample and a few neighbours) is no component — its inliers join the
//   leftovers and the rounds go on. Leftover samples become a uniform component of their weight
//   share. Unless nothing at all is supported: then the heaviest unsupported candidate with >= 4
//   distinct inliers becomes the component, or, for an input of fewer than 4 distinct samples (a
//   posterior collapsed onto a few particles), the ML fit of the input — information a uniform fit
//   would forget; either way at least min_weight stays uniform (the stand-in is scaled to
//   1 - min_weight when its leftovers are less). The options say where and why the constants
//   differ from Glover's.
//
// EmFitter — expectation-maximization for a Bingham mixture with an optional uniform component:
//     E-step  r_ic = alpha_c B_c(x_i) / sum_d alpha_d B_d(x_i)  (in log space, log-sum-exp),
//             L    = sum_i w_i log sum_c alpha_c B_c(x_i) / sum_i w_i;
//     M-step  alpha_c = sum_i w_i r_ic / sum_i w_i,
//             B_c     = fit_bingham(S_c),  S_c = sum_i w_i r_ic x_i x_i^T / sum_i w_i r_ic
//             (the exact ML fit to the responsibility-weighted scatter; the uniform component has
//             no parameter but its weight);
//   started from the sample-consensus fit (default) or from k-means++ seeding on the sign-free
//   distance 1 - (q . q')^2, stopped when L changes by less than `tolerance` nats; components
//   whose weight falls below min_weight are dropped.
//
// Determinism: every random choice comes from PCG stream numbers fixed by (round, trial) or by the
// initialization step, and all parallel work (TBB, in the caller's task_arena; one thread works)
// is split into fixed blocks whose partial sums are combined in block order, so a seed gives the
// same mixture, bit for bit, on any thread count.
//
// Weighted samples: weights w_i >= 0 (any positive sum; empty span = all 1) act as multiplicities:
// random subsets are drawn with probabilities proportional to w_i, all sums are weighted, and
// thresholds are weight shares — a sample of weight 3 behaves like three copies of it, except that
// it is one distinct sample (min_inliers). Exact copies of a sample that follow it directly (the
// output of a resampler, whose ancestors are ascending) are merged into one sample of their summed
// weight, so they too count once; copies elsewhere in the input count as distinct samples. The SMC
// filter passes its resampled particles as distinct ancestors weighted by their copy counts.
//
// Work space: the per-sample buffers (remaining samples, masks, per-block sums, thread-local
// scratch) are owned by the fitter and reused, so a fitter object fits many sample sets without
// reallocating them once it has seen the largest. Sample consensus then allocates nothing per fit
// (tests/test_step_allocations.cpp counts); EM still allocates its small per-iteration lists.
#include "bmm/kernels/soa.hpp"
#include "bmm/models/fit.hpp"
#include "bmm/models/mixture.hpp"

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>

namespace bmm {

/// What the last fit did.
struct MixtureFitSummary {
  /// The fitter's name ("sample_consensus" or "em"); a static string.
  const char* fitter = "";
  /// Input samples (including samples of weight 0).
  std::size_t samples = 0;
  /// Bingham components of the result, the uniform component not counted.
  std::size_t components = 0;
  /// Weight of the uniform component of the result (0 when it has none).
  double uniform_weight = 0;
  /// Sample consensus: rounds run (including the final, rejected one). EM: E-steps run.
  int iterations = 0;
  /// Candidate Bingham fits scored by sample consensus (also when it initializes EM).
  std::uint64_t candidates = 0;
  /// EM: components dropped because their weight vanished.
  std::size_t dropped = 0;
  /// Sample consensus: distinct samples fitted (positive weight, adjacent exact copies merged).
  std::size_t distinct_samples = 0;
  /// Sample consensus: rounds whose component had the weight and contrast of a component but fewer
  /// than min_inliers effective distinct samples (e.g. one particle copied by resampling); their
  /// inliers went to the uniform component. Without the candidate promoted when nothing else is
  /// supported (file comment).
  std::size_t unsupported = 0;
  /// Sample consensus: the weight share of those inliers (part of uniform_weight).
  double unsupported_weight = 0;
  /// Sample consensus: stopped by its acceptance tests or by running out of samples, not by
  /// max_components. EM: the log-likelihood change fell below the tolerance.
  bool converged = false;
  /// EM: mean log-likelihood per unit sample weight, (1 / sum w) sum_i w_i log BMM(x_i), at the last
  /// E-step (nats). NaN for sample consensus, which does not compute it.
  double log_likelihood = std::numeric_limits<double>::quiet_NaN();
  /// Wall-clock time of fit(), seconds.
  double seconds = 0;
};

/// The interface every mixture fitter implements; the SMC filter holds one by pointer, so fitters
/// swap without touching anything else.
class MixtureFitter {
 public:
  virtual ~MixtureFitter() = default;

  /// Fits a mixture to `samples` (unit quaternions within kUnitNormTolerance; q and -q are the
  /// same rotation), weighted by `weights` (empty = equal weights; else one finite weight >= 0 per
  /// sample, positive sum). The same (samples, weights, seed) give the same mixture on any thread
  /// count. Throws std::invalid_argument naming the first bad sample or weight, a size mismatch,
  /// or an empty sample set.
  ///
  /// This form writes the result into `out`, reusing its storage: with the fitter's work space
  /// reserved (reserve()) and `out` holding (or having reserved) max_components + 1 components, a
  /// sample-consensus fit performs no heap allocation (the SMC step relies on that).
  virtual void fit(QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed,
                   BinghamMixture& out) = 0;
  /// Convenience forms returning a new mixture.
  BinghamMixture fit(QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed) {
    BinghamMixture out;
    fit(samples, weights, seed, out);
    return out;
  }
  BinghamMixture fit(QuaternionSpan<double> samples, std::uint64_t seed) {
    return fit(samples, {}, seed);
  }

  /// Optional: allocates (and touches) the work space for fits of up to max_samples samples, so that
  /// the first fit does not pay for it (the page faults of its buffers). Later fits of up to that
  /// many samples then reuse it.
  virtual void reserve(std::size_t max_samples, bool weighted = false) = 0;

  /// The most components (a uniform one included) fit() can return: the SMC filter reserves its
  /// posterior's storage with it, which is what keeps its steps allocation-free.
  virtual std::size_t max_components() const = 0;

  /// What the last fit() did (all zero before the first).
  virtual const MixtureFitSummary& summary() const = 0;
  /// A short static name: "sample_consensus" or "em" for the built-in fitters.
  virtual const char* name() const = 0;
};

/// Constants of the greedy sample consensus. [Glover's value] where ours differs, and why. The
/// failure counts behind the choices (runs that did not return the true number of components on
/// four generated sets) are tabulated in docs/mixture-fit.md.
struct SampleConsensusOptions {
  /// Candidates per round [100]. With local subsets (neighborhood > 0) nearly every candidate lies
  /// in a single component, so the trials only have to hit a good one: a component holding a share e
  /// of the remaining samples gets no seed in 16 trials with probability (1 - e)^16 (2.8% at e = 0.2)
  /// and is then found in a later round (docs/mixture-fit.md: no failure with 8 or 16; 16 for
  /// margin). In [1, 65535].
  int trials_per_round = 16;
  /// Samples per random subset [4, the minimal one]: at most this many (all of a smaller scoring
  /// subset), at least 4 distinct, the fewest with a full-rank 4 x 4 scatter. Why 16: the scatter of
  /// 4 samples is a Wishart matrix with 4 degrees of freedom in the 3 tangent directions, so its
  /// small eigenvalues scatter over orders of magnitude (one concentration at the -1e5 clamp and
  /// another at -12 in one and the same component); such needles score by luck, and an elongated
  /// one that reaches a second component can win and grow into a merge (docs/mixture-fit.md: merges
  /// with 4-point subsets, none with 16). In [4, 256].
  int subset_size = 16;
  /// 0: Glover's subsets, drawn uniformly from all remaining samples. k > 0: NAPSAC-style local
  /// subsets, a random seed sample and subset_size - 1 others drawn from its k nearest (largest
  /// (q . q')^2) in the scoring subset. Why: a uniform subset lies in one component with
  /// probability sum_c e_c^subset_size — 1/27 for three equal components with 4 samples, 1/64 for
  /// four — so 100 uniform trials miss a pure subset 2% and 21% of the time and fit one Bingham
  /// across components (docs/mixture-fit.md: uniform 4-sample subsets fail on most runs), while a
  /// local subset is pure when its seed's component has more than k samples in the scoring
  /// subset. 32 of 1024 is a 3% neighbourhood; smaller components are found in later rounds, when
  /// their share has grown.
  /// 0 or in [subset_size - 1, scoring_samples - 1].
  int neighborhood = 32;
  /// Remaining samples each candidate is scored on, drawn stratified (probability proportional to
  /// weight) each round; all remaining samples when fewer [all]. Scoring on all 100k samples costs
  /// trials x 100k densities per round; 1024 estimate a component's share e
  /// with standard error sqrt(e (1 - e) / 1024) <= 0.016, enough to rank candidates, while the
  /// accepted component's weight and fit use all samples. In [64, 2^24].
  std::size_t scoring_samples = 1024;
  /// Inlier floor tau = log(1 / (2 pi^2)) + inlier_log_margin [0]: x is an inlier of B if
  /// log B(x) > tau. -2 counts x as an inlier when B explains it better than a uniform component of
  /// e^-2 = 0.14 times B's weight, the posterior assignment in a mixture with up to ~12% outliers. It
  /// shrinks the tails left out of a component (the truncation bias of its refit, and the leftover
  /// "shell" that later rounds would fit): for K = (k, k, k) the share of B below the floor falls
  /// from 0.19% to 0.03% at k = -100, 1.0% -> 0.16% at -30, 4.6% -> 0.7% at -10 (Gaussian limit),
  /// while the region above it grows ~1.5x (at k = -100 from 0.9% to 1.3% of S^3), so few uniform
  /// outliers fall inside. Finite.
  double inlier_log_margin = -2.0;
  /// Candidates are scored above a higher level tau_s = log(1 / (2 pi^2)) + score_log_margin [0,
  /// tau_s = tau]: score = sum_j w_j max(0, log B(x_j) - tau_s), Glover's floored log-likelihood
  /// sum_j max(log B(x_j), tau_s) less a constant. Why higher: a single-component score near the
  /// uniform level prefers one broad Bingham spanning several clusters to any one cluster (for
  /// the 4-fold mixture: a great circle with mean log-density ~0.8 over 95% of the samples beats a
  /// K = -120 cluster with ~3.3 over 40% unless tau_s > -1.0), and the greedy then keeps the merge
  /// (docs/mixture-fit.md: score margin 0 merges on the sets with outliers). At +3
  /// (densities above 20x uniform) compact candidates win, while a K = (-27, -27, -27) component,
  /// the broadest of the paper's measurement models, still has 83% of its mass above tau_s. Finite.
  double score_log_margin = 3.0;
  /// Refinement passes of every candidate before it is scored (refit on its inliers in the scoring
  /// subset) [0]. Local subsets are too concentrated (the 32 nearest samples are the core of their
  /// component) and a pass roughly doubles their radius; the finalists' refinement below makes this
  /// unnecessary (docs/mixture-fit.md: no failure either way), and a pass doubles a trial's cost.
  /// In [0, 100].
  int candidate_refinement_passes = 0;
  /// The best `finalists` candidates (by that score) are refined on the scoring subset to their
  /// fixed point and scored again; the best of them is the round's component [1, Glover's best
  /// raw candidate]. Why: after one pass a candidate stretched across two clusters (a seed between
  /// them) can still outscore the compact ones, which have not reached their full size; at the
  /// fixed point the compact component scores higher (docs/mixture-fit.md: merges with 1 finalist,
  /// none with 4). In [1, 65535].
  int finalists = 4;
  /// Refinement passes of a finalist [0: Glover refits once, on all inliers of the raw candidate]:
  /// refit on its inliers in the scoring subset until they stop changing (typically 2-4 passes);
  /// the winner then classifies all remaining samples. In [0, 100].
  int refinement_passes = 8;
  /// Fewest effective distinct inlier samples of a component, n_eff = (sum w)^2 / sum w^2 over its
  /// inliers (= their number for equal weights) [20 samples, copies counted]: 4, the minimal
  /// subset (fewer distinct samples have a singular scatter, whose ML concentrations are infinite:
  /// the fit clamps them at FitOptions::min_kappa), so that a four-sample input still gives its
  /// Bingham; large inputs are governed by min_weight. Why effective and distinct: after resampling
  /// a lone particle near a flipped measurement can hold 1-10% of the posterior as ~1000 copies;
  /// counted as samples they pass every other test and become a component with K at the clamp
  /// (-1e5) whose peak density wins the MAP estimate (docs/mixture-fit.md has the SMC runs this
  /// broke). A component that fails this
  /// test gives its inliers to the uniform component, and the search goes on (but see the file
  /// comment for a fit where nothing is supported). >= 1.
  std::size_t min_inliers = 4;
  /// Smallest weight share of the total a new component may take [none: 20 samples].
  /// 20 of 100k is 0.02%: Glover's loop goes on fitting components to the leftover tails and
  /// outliers until its 100-round cap. 1% keeps every hypothesis the SMC posterior can resolve
  /// (1000 of 100k particles). In [0, 1).
  double min_weight = 0.01;
  /// A new component must make its inlier region denser than uniform [no such test]: the inliers'
  /// share of the remaining weight must be at least min_contrast x rho, rho the share of S^3 (uniform
  /// measure) where log B > tau, a Monte Carlo estimate on uniform_reference_points fixed uniform
  /// quaternions. Why: on uniform leftovers a fitted Bingham collects about rho of them (contrast
  /// ~1) however many that is, so without the test outliers become spurious broad components until
  /// max_components (docs/mixture-fit.md: min_contrast = 1 fails on every set with outliers); a
  /// real component has e / rho >> 2 (K = -100 holding 10% of the remaining samples:
  /// 0.1 / 0.013 = 8). Finite, >= 1.
  double min_contrast = 2.0;
  /// Most Bingham components [100]. 32 holds the paper's 28-component view model (a first SMC
  /// posterior is that mixture) and bounds the cost (one round per component). In [1, 1000].
  int max_components = 32;
  /// Uniform quaternions for rho (drawn once per fitter, fixed stream): standard error
  /// sqrt(rho / 4096) = 0.002 at rho = 0.013. In [256, 2^24].
  std::size_t uniform_reference_points = 4096;
  /// The ML fit of the components. Candidates, which are only scored and classify samples, are
  /// fitted with Newton's tolerance relaxed to max(fit.tolerance, 1e-6) (fewer Newton steps).
  FitOptions fit{};

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class SampleConsensusFitter final : public MixtureFitter {
 public:
  /// Validates `options` (std::invalid_argument with the reason).
  explicit SampleConsensusFitter(const SampleConsensusOptions& options = {});
  ~SampleConsensusFitter() override;
  SampleConsensusFitter(SampleConsensusFitter&&) noexcept;
  SampleConsensusFitter& operator=(SampleConsensusFitter&&) noexcept;

  using MixtureFitter::fit;
  void fit(QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed,
           BinghamMixture& out) override;
  void reserve(std::size_t max_samples, bool weighted = false) override;
  std::size_t max_components() const override;
  const MixtureFitSummary& summary() const override { return summary_; }
  const char* name() const override { return "sample_consensus"; }
  const SampleConsensusOptions& options() const { return options_; }

 private:
  struct Workspace;
  SampleConsensusOptions options_;
  std::unique_ptr<Workspace> work_;
  MixtureFitSummary summary_;
};

/// How EM gets its starting mixture.
enum class EmInitialization {
  /// The sample-consensus fit of the same samples and seed (its component count, modes, weights).
  sample_consensus,
  /// k-means++ seeding of `components` centres on a stratified subsample (distance
  /// 1 - (q . c)^2, sign-free), one hard assignment, an ML fit per cluster.
  kmeans_plus_plus,
};

struct EmOptions {
  EmInitialization initialization = EmInitialization::sample_consensus;
  /// The consensus used by EmInitialization::sample_consensus.
  SampleConsensusOptions consensus{};
  /// Bingham components to seed with EmInitialization::kmeans_plus_plus (fewer if the subsample has
  /// fewer distinct rotations). In [1, 1000].
  int components = 4;
  /// EmInitialization::kmeans_plus_plus only: independent seedings (each its own PCG stream of the
  /// seed), each followed by EM; the run with the highest final log-likelihood is kept (ties: the
  /// earlier). One k-means++ seeding lands EM in a local optimum (two centres in one cluster) for a
  /// large share of seeds, so restarts are what makes it dependable. In [1, 1000].
  int restarts = 1;
  /// Subsample size for k-means++ (stratified, probability proportional to weight): seeding costs
  /// components passes over it. 4096 puts ~40 samples in a 1% component. >= 64.
  std::size_t init_samples = 4096;
  /// Include a uniform component (density 1 / (2 pi^2), only its weight is estimated): outliers
  /// then do not widen the Bingham components.
  bool uniform_component = true;
  /// The uniform component starts with at least this weight (EM cannot grow a zero weight). On data
  /// without outliers it shrinks by a factor ~rho (the share of S^3 the components cover) per
  /// iteration and is dropped at min_weight. In (0, 1).
  double initial_uniform_weight = 0.01;
  /// E-steps at most. >= 1.
  int max_iterations = 100;
  /// Stop when the mean log-likelihood per unit weight changes by less than this (nats): started
  /// from the consensus, EM then stops within a few E-steps, with concentrations and weights far
  /// closer to its fixed point than their sampling error (sqrt(2 / n_c), ~1% for 20k samples in a
  /// component). > 0.
  double tolerance = 1e-6;
  /// Components (Bingham or uniform) whose weight falls below this are dropped and the rest
  /// renormalized: 1e-3 is 100 of 100k samples, still a well-determined fit. In [0, 1).
  double min_weight = 1e-3;
  /// The M-step's ML fit.
  FitOptions fit{};

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class EmFitter final : public MixtureFitter {
 public:
  /// Validates `options` (std::invalid_argument with the reason).
  explicit EmFitter(const EmOptions& options = {});
  ~EmFitter() override;
  EmFitter(EmFitter&&) noexcept;
  EmFitter& operator=(EmFitter&&) noexcept;

  using MixtureFitter::fit;
  void fit(QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed,
           BinghamMixture& out) override;
  void reserve(std::size_t max_samples, bool weighted = false) override;
  /// EM from a given starting mixture (its Bingham components and weights; a uniform component of
  /// it, K = 0, is taken as EM's uniform component). Deterministic: EM draws no random numbers.
  BinghamMixture fit_from(const BinghamMixture& start, QuaternionSpan<double> samples,
                          std::span<const double> weights);
  std::size_t max_components() const override;
  const MixtureFitSummary& summary() const override { return summary_; }
  const char* name() const override { return "em"; }
  const EmOptions& options() const { return options_; }

 private:
  struct Workspace;
  BinghamMixture run(const BinghamMixture& start, QuaternionSpan<double> samples,
                     std::span<const double> weights, double total_weight);
  EmOptions options_;
  std::unique_ptr<Workspace> work_;
  std::unique_ptr<SampleConsensusFitter> consensus_;
  MixtureFitSummary summary_;
};

/// Chooses a fitter by value.
enum class MixtureFitMethod { sample_consensus, em };

struct MixtureFitOptions {
  MixtureFitMethod method = MixtureFitMethod::sample_consensus;
  SampleConsensusOptions consensus{};
  EmOptions em{};

  /// Empty if valid (the chosen method's options), otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// The most components (the uniform one included) a fitter with these options can return, for
/// reserving the output mixture's storage: make_mixture_fitter(options)->max_components().
std::size_t max_fitted_components(const MixtureFitOptions& options);

/// The fitter `options.method` names, with its options (validated: std::invalid_argument).
std::unique_ptr<MixtureFitter> make_mixture_fitter(const MixtureFitOptions& options = {});

inline std::size_t SampleConsensusFitter::max_components() const {
  return max_fitted_components({.method = MixtureFitMethod::sample_consensus, .consensus = options_});
}
inline std::size_t EmFitter::max_components() const {
  return max_fitted_components({.method = MixtureFitMethod::em, .em = options_});
}

}  // namespace bmm
