#pragma once
// Private to the mixture fitters (mixture_fit.cpp, sample_consensus.cpp, consensus_*.cpp,
// em_fit.cpp, kmeans_plus_plus.cpp): the fixed work blocks of every parallel pass, weighted second
// moments, the input check, and the constants more than one of them uses.
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/kernels/moments.hpp"

#include <Eigen/Core>

#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <span>
#include <vector>

namespace bmm::fit_impl {

/// log of the uniform density on S^3, log(1 / (2 pi^2)).
inline const double kLogUniform = -std::log(2.0 * std::numbers::pi * std::numbers::pi);

/// Samples per task of every parallel pass. Fixed (never derived from the thread count), and the
/// per-block partial sums are combined in block order: results are identical on any thread count.
constexpr std::size_t kBlock = 2048;
/// The fewest samples whose 4 x 4 scatter has full rank (finite ML concentrations).
constexpr std::size_t kMinimalSubset = 4;
/// PCG streams of one consensus round: stream r * kStreamsPerRound draws the scoring subset,
/// r * kStreamsPerRound + 1 + t is trial t (trials_per_round < kStreamsPerRound, validated).
constexpr std::uint64_t kStreamsPerRound = std::uint64_t{1} << 16;
/// EM's k-means++ seeding uses streams from here on (far above any consensus round's).
constexpr std::uint64_t kEmStreamBase = std::uint64_t{1} << 48;

inline std::size_t blocks_of(std::size_t n) { return (n + kBlock - 1) / kBlock; }

inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// ---------------------------------------------------------------------------------------------
// Weighted second moments: weight = sum f, s = sum f (ww, wx, wy, wz, xx, xy, xz, yy, yz, zz),
// squares = sum f^2, count = #{f > 0} (bmm/kernels/moments.hpp).

struct Moments : SecondMomentSums {
  void add(const Moments& o) {
    weight += o.weight;
    squares += o.squares;
    for (int k = 0; k < 10; ++k) s[k] += o.s[k];
    count += o.count;
  }
  /// Kish's effective number of samples (sum f)^2 / sum f^2: the number of distinct samples when
  /// the weights are their multiplicities and equal, fewer when a few samples carry most weight.
  double effective_count() const { return squares > 0 ? weight * weight / squares : 0.0; }
  /// The scatter matrix sum f x x^T / sum f, scaled to unit trace (samples are unit only within
  /// kUnitNormTolerance), as fit_bingham(Matrix4d) expects.
  Eigen::Matrix4d scatter() const {
    Eigen::Matrix4d S;
    S << s[0], s[1], s[2], s[3], s[1], s[4], s[5], s[6], s[2], s[5], s[7], s[8], s[3], s[6], s[8], s[9];
    return S / S.trace();
  }
};

/// Adds f[i] * monomials(q[i]) for i < q.size() (the kernel bmm::accumulate_second_moments).
inline void accumulate_moments(QuaternionSpan<double> q, const double* f, Moments& m) { accumulate_second_moments(q, f, m); }

inline QuadraticFormCoefficients<double> coefficients_of(const Bingham& b, double log_weight = 0) {
  auto c = QuadraticFormCoefficients<double>::from_parameter_matrix(b.parameter_matrix(), b.log_normalizer());
  c.offset += log_weight;
  return c;
}

// ---------------------------------------------------------------------------------------------
// Input validation, once per fit (the passes below trust their input).

struct InputInfo {
  double total_weight = 0;
  std::size_t positive = 0;    // samples of positive weight
  std::size_t duplicates = 0;  // samples equal to the one before them (exact copies, adjacent)
};

/// Per-block tallies of validate_input.
struct InputBlock {
  std::size_t bad = 0, positive = 0, duplicates = 0;
  double weight = 0;
};
/// Validates the input of a fit (what MixtureFitter::fit documents; std::invalid_argument naming
/// the first bad sample or weight, `where` the function). Also fills `block_weights` (if given)
/// with the weight sum of each kBlock block and `prefix` (if given, n entries) with the running
/// weight sums from each block's first sample.
InputInfo validate_input(const char* where, QuaternionSpan<double> q, std::span<const double> weights,
                         std::vector<InputBlock>& blocks, std::vector<double>* block_weights = nullptr,
                         double* prefix = nullptr);

/// A read-only (samples, weights) pair, contiguous: the caller's input.
struct Source {
  QuaternionSpan<double> q;
  std::span<const double> w;  // empty: all 1
  std::size_t size() const { return q.size(); }
  double weight(std::size_t i) const { return w.empty() ? 1.0 : w[i]; }
};

}  // namespace bmm::fit_impl
