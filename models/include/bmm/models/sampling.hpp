#pragma once
// Drawing samples from a Bingham distribution, deterministic for a seed on any thread count.
//
// Work is cut into fixed blocks of `block_size` samples; block b draws from PCG stream
// first_stream + b of the seed, so the output depends on (seed, n, options) only, never on how
// oneTBB schedules blocks.
//
// Both samplers work in the Bingham's eigenbasis (coordinates c = V^T x) and rotate by V at the end.
// metropolis_hastings (Glover): proposal x' = y / |y|, y ~ N(0, S), S = V diag(m) V^T the scatter
//   (m = Bingham::moments()), i.e. the angular central Gaussian ACG(S) with density
//   g(x) ∝ (x^T S^-1 x)^-2; accept with min(1, B(x') g(x) / (B(x) g(x'))). One chain per block,
//   started at the mode, `burn_in` states discarded, then every `thinning`-th state kept.
// exact (Kent, Ganeiber & Mardia 2018): lambda_i = -k_i (lambda_4 = 0), b in [1, 4] solving
//   sum_i 1 / (b + 2 lambda_i) = 1; candidate y_i ~ N(0, 1 / (1 + 2 lambda_i / b)), x = y / |y|,
//   t = sum_i lambda_i x_i^2, accepted if log U < -t + (4 - b)/2 + 2 log((b + 2t) / 4).
//   I.i.d.; expected acceptance F(K) sqrt(det(I + 2 Lambda / b)) (b/4)^2 e^{(4-b)/2} / (2 pi^2):
//   1 at K = 0, 0.98 at (-1,-1,-1), 0.84 at (-10,-2,-1), -> 0.447 as all k_i -> -infinity.
#include "bmm/kernels/soa.hpp"
#include "bmm/models/bingham.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

namespace bmm {

enum class SamplingMethod {
  /// Glover's independence Metropolis-Hastings with the angular central Gaussian proposal.
  metropolis_hastings,
  /// Kent, Ganeiber & Mardia rejection sampling with an ACG envelope (exact, i.i.d.).
  exact,
};

struct SamplingOptions {
  SamplingMethod method = SamplingMethod::exact;
  /// MH: proposals discarded at the start of each chain (chains start at the mode); <= 1e6.
  int burn_in = 100;
  /// MH: keep every `thinning`-th state of the chain; <= 1e4.
  int thinning = 1;
  /// Samples per block: one PCG stream (and, for MH, one chain) per block.
  std::size_t block_size = 4096;
  /// Block b uses PCG stream first_stream + b. Two calls with the same seed and first_stream draw
  /// the same variates; callers sampling several distributions under one seed (one per mixture
  /// component, say) give each call a disjoint stream range, e.g. first_stream = component << 32.
  std::uint64_t first_stream = 0;

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// What a sampling run did, summed over blocks in block order.
struct SamplingSummary {
  SamplingMethod method = SamplingMethod::exact;
  std::size_t samples = 0;
  std::size_t blocks = 0;
  /// MH: chain steps including burn-in (blocks * burn_in + samples * thinning);
  /// exact: candidates drawn.
  std::uint64_t proposals = 0;
  /// MH: accepted moves; exact: accepted candidates (= samples).
  std::uint64_t accepted = 0;

  double acceptance_rate() const {
    return proposals == 0 ? 1.0 : static_cast<double>(accepted) / static_cast<double>(proposals);
  }
};

/// Fills `out` with out.size() samples from `b`, TBB-parallel over blocks. Throws
/// std::invalid_argument if `options` is invalid or the four component spans differ in length.
SamplingSummary sample(const Bingham& b, std::uint64_t seed, MutableQuaternionSpan<double> out,
                       const SamplingOptions& options = {});

/// Convenience: n samples in a new array.
QuaternionArray<double> sample(const Bingham& b, std::size_t n, std::uint64_t seed,
                               const SamplingOptions& options = {});

}  // namespace bmm
