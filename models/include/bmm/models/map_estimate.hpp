#pragma once
// MAP (maximum a posteriori) orientation of a Bingham mixture, as in the paper (sec. II-B): draw
// `samples` quaternions from the mixture (50,000 by default), evaluate log BMM at each (the SIMD
// kernel, float arithmetic by default), keep the most probable; then, optionally, refine that sample by a local ascent
// of log BMM on S^3.
//
// Refinement (refine_mode): projected Newton ascent on f(q) = log BMM(q) = log sum_i exp(e_i(q)),
// e_i = q^T A_i q + log alpha_i - log F_i, with responsibilities p_i = exp(e_i - f):
//
//   Euclidean gradient  g = 2 sum_i p_i A_i q,
//   Euclidean Hessian   H = 2 sum_i p_i A_i + 4 sum_i p_i (A_i q)(A_i q)^T - g g^T,
//   on S^3, in the orthonormal tangent basis T = [q o i, q o j, q o k] (Hamilton products with the
//   unit pure quaternions, all orthogonal to q):
//   g_T = T^T g,   H_T = T^T H T - (q . g) I_3   (the Riemannian Hessian of f restricted to S^3).
//
// The step solves H_T d = -g_T with H_T's eigenvalues replaced by -max(|lambda|, 1e-12 max|lambda|)
// (so d is an ascent direction even where f is not concave, e.g. between two modes), capped at
// kMaxStepRadians, and moves along the geodesic q cos|d| + (T d / |d|) sin |d|. A step is accepted
// only if it increases f, otherwise halved (up to 40 times); so f(refined) >= f(start) always. It
// stops (converged) when the Newton step is shorter than `step_tolerance` radians (quadratic
// convergence near a nondegenerate maximum) or when no halving increases f (the maximum to
// rounding, or a flat region such as a uniform component alone), otherwise after `max_iterations`.
#include "bmm/kernels/quaternion.hpp"
#include "bmm/kernels/soa.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace bmm {

struct RefineOptions {
  /// Newton iterations at most; in [0, 10000].
  int max_iterations = 50;
  /// Converged when the (uncapped) Newton step is shorter than this, in radians on S^3; > 0.
  double step_tolerance = 1e-10;

  /// Largest step per iteration, radians on S^3 (a quarter of the way to the antipode).
  static constexpr double kMaxStepRadians = 0.78539816339744830962;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

struct MapOptions {
  /// Samples drawn from the mixture (the paper: 50,000); >= 1.
  std::size_t samples = 50000;
  /// How they are drawn (sampler, block size; see mixture_sampling.hpp).
  MixtureSamplingOptions sampling;
  /// Arithmetic of the ranking pass (log BMM of every sample, kernel of mixture_kernel.hpp):
  /// float32 has twice the SIMD lanes and its error (~1e-7 (sum|A| + |log F|), a few 1e-4 nats at k ~ -1000)
  /// can only swap samples whose densities agree to that, which the refinement then climbs from
  /// alike; float64 for an exact arg-max over the samples (e.g. without refinement).
  Precision ranking_precision = Precision::float32;
  /// Refine the best sample by the Newton ascent above.
  bool refine = true;
  RefineOptions refinement;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

struct RefinedMode {
  /// The refined quaternion (unit, sign chosen with w >= 0).
  Quaternion mode;
  /// log BMM at the start and at `mode` (scalar double evaluation); log_density >= start_log_density.
  double start_log_density = 0;
  double log_density = 0;
  /// Newton iterations taken, and whether the step fell below the tolerance.
  int iterations = 0;
  bool converged = false;
};

/// The Newton ascent of log BMM from `start` (any nonzero quaternion; normalized). Throws
/// std::invalid_argument on invalid options or a zero/non-finite start, std::logic_error on an
/// empty mixture. Allocates a small per-call table of the components' A_i (see MapEstimator for the
/// buffer-reusing form).
RefinedMode refine_mode(const BinghamMixture& m, const Quaternion& start, const RefineOptions& options = {});

struct MapEstimate {
  /// The MAP estimate (unit, w >= 0) and log BMM there (scalar double evaluation).
  Quaternion mode;
  double log_density = 0;
  /// The most probable sample and its log BMM from the ranking kernel (before refinement).
  Quaternion best_sample;
  double best_sample_log_density = 0;
  /// Refinement iterations (0 without refinement) and convergence (false without refinement).
  int refine_iterations = 0;
  bool converged = false;
};

/// Owns the sample, log-density, component-count and refinement buffers and reuses them: after a
/// first call, further calls with the same sample count and no more components do not reallocate
/// them, nor does bmm::sample. Not
/// thread-safe: one estimator per thread; each estimate() is TBB-parallel inside. The result
/// depends on (mixture, seed, options) only, not on the thread count: the samples are
/// deterministic (mixture_sampling.hpp), the kernel is, and ties in the arg-max go to the lowest
/// sample index.
class MapEstimator {
 public:
  /// Validates the options (std::invalid_argument naming the problem).
  explicit MapEstimator(const MapOptions& options = {});

  MapEstimate estimate(const BinghamMixture& m, std::uint64_t seed);

  /// The warm-up for a control loop: sizes every buffer for options().samples samples and mixtures
  /// of up to `max_components` components, and writes them once (so their pages are in memory before
  /// the first estimate), and starts the calling thread's arena's oneTBB threads (warm_up_threads).
  /// After it, estimate() of any mixture of at most that many components from that arena allocates
  /// nothing, the first call included. A smaller size than before changes nothing.
  void reserve(std::size_t max_components);

  const MapOptions& options() const { return options_; }
  /// The samples and their log-densities of the last estimate() call.
  QuaternionSpan<double> samples() const { return samples_.view(); }
  std::span<const double> log_densities() const { return log_density_; }

 private:
  MapOptions options_;
  QuaternionArray<double> samples_;
  AlignedVector<double> log_density_;
  std::vector<std::size_t> counts_;
  std::vector<Eigen::Matrix4d> A_;
  std::vector<double> offsets_;
};

}  // namespace bmm
