#pragma once
// Drawing samples from a Bingham distribution, deterministic for a seed on any thread count.
//
// Work is cut into fixed blocks of `block_size` samples, TBB-parallel over blocks. Block b has
// kSamplingLanes = 8 SIMD lanes; lane j draws from the pcg32 stream (PCG XSH-RR 64/32, exactly
// pcg-cpp's pcg32(seed, stream))
//
//   stream = (first_stream + b) * kSamplingLanes + j,
//
// injective over blocks first_stream + b < 2^60 (pcg32 streams are 63-bit). The lane count is a
// constant, not the register width, so the mapping is the same on SSE2, AVX2 and AVX-512 builds.
// The output depends on (seed, n, options) only, never on the thread count or on how oneTBB
// schedules blocks; a block's output does not depend on n either (a shorter call is a prefix,
// block by block). bmm::sample allocates nothing.
//
// Numeric contract. Uniforms are (2k + 1) 2^-53 with k = 52 bits of two consecutive pcg32 outputs
// (exact, in (0, 1)). Both samplers draw their ACG candidates as the direction of
// Omega^-1/2 w with w uniform on S^3, w = (sqrt(rho) cos t1, sqrt(rho) sin t1, sqrt(1 - rho) cos t2,
// sqrt(1 - rho) sin t2), rho, t1 / 2 pi, t2 / 2 pi uniform: the same law as normalizing a Gaussian
// (|z_1,2|^2 / |z|^2 ~ U(0, 1) for z ~ N(0, I_4)), without logs or normals. sin and cos of 2 pi u
// use an exact reduction in u and Cephes' polynomials (<= 1 ulp of 1 measured), exp and sqrt are
// xsimd's (no libm), so the values are reproducible for one build (architecture and compiler) and
// differ between builds only in the last bits (FMA contraction), except where such a difference
// flips an accept decision (~1e-16 per candidate) and reorders the rest of that block. Samples
// are unit quaternions to within 1e-14.
//
// Both samplers work in the Bingham's eigenbasis (coordinates c = V^T x) and rotate by V at the end.
// metropolis_hastings (Glover): proposal x' = y / |y|, y ~ N(0, S), S = V diag(m) V^T the scatter
//   (m = Bingham::moments()), i.e. the angular central Gaussian ACG(S) with density
//   g(x) ∝ (x^T S^-1 x)^-2; accept with min(1, B(x') g(x) / (B(x) g(x'))), computed as
//   U |y'|^4 < exp(L(c') - L(c)) |y|^4 with y = S^1/2 w, w uniform on S^3 (the same direction
//   law), so x^T S^-1 x = 1 / |y|^2, and L(c) = sum k_i c_i^2. One chain per lane
//   (kSamplingLanes per block), each started at the mode, `burn_in` states discarded, then every
//   `thinning`-th state kept; sample i of a block comes from its chain i mod kSamplingLanes.
//   Every step draws the proposal and the uniform in every lane.
// exact (Kent, Ganeiber & Mardia 2018): lambda_i = -k_i (lambda_4 = 0), b in [1, 4] solving
//   sum_i 1 / (b + 2 lambda_i) = 1; candidate x = y / |y|, y_i ~ N(0, 1 / (1 + 2 lambda_i / b)),
//   t = sum_i lambda_i x_i^2, accepted if U < exp(-t + (4 - b)/2) ((b + 2t) / 4)^2.
//   I.i.d.; expected acceptance F(K) sqrt(det(I + 2 Lambda / b)) (b/4)^2 e^{(4-b)/2} / (2 pi^2):
//   1 at K = 0, 0.98 at (-1,-1,-1), 0.84 at (-10,-2,-1), -> 0.447 as all k_i -> -infinity.
//   The lanes of a block each draw a candidate per round (rho, t1, t2, then U); the accepted
//   ones are written in lane order, the block stops at its count.
#include "bmm/kernels/soa.hpp"
#include "bmm/models/bingham.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace bmm {

/// SIMD lanes (pcg32 streams, MH chains) per block; see the stream mapping above.
inline constexpr std::size_t kSamplingLanes = 8;
/// Block numbers first_stream + b must stay below this (distinct pcg32 streams).
inline constexpr std::uint64_t kSamplingBlockLimit = std::uint64_t{1} << 60;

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
  /// Samples per block: kSamplingLanes pcg32 streams (and, for MH, chains) per block; >= 1.
  std::size_t block_size = 4096;
  /// Block b is block number first_stream + b of the seed (its lanes use the pcg32 streams
  /// (first_stream + b) * kSamplingLanes + j); < kSamplingBlockLimit = 2^60. Two calls with the
  /// same seed and first_stream draw the same variates; callers sampling several distributions
  /// under one seed (one per mixture component, say) give each call a disjoint block range, e.g.
  /// first_stream = component << 32.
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
  /// MH: counted chain steps, chains * burn_in + samples * thinning, with
  /// chains = sum over blocks of min(kSamplingLanes, block samples) (lanes with no kept state and
  /// steps after a chain's last kept state are not counted);
  /// exact: candidates examined, in lane order, up to the one that completed each block.
  std::uint64_t proposals = 0;
  /// MH: accepted moves; exact: accepted candidates (= samples).
  std::uint64_t accepted = 0;

  double acceptance_rate() const {
    return proposals == 0 ? 1.0 : static_cast<double>(accepted) / static_cast<double>(proposals);
  }
};

/// Fills `out` with out.size() samples from `b`, TBB-parallel over blocks. Throws
/// std::invalid_argument if `options` is invalid, the four component spans differ in length or
/// first_stream + blocks exceeds kSamplingBlockLimit. No heap allocation.
SamplingSummary sample(const Bingham& b, std::uint64_t seed, MutableQuaternionSpan<double> out,
                       const SamplingOptions& options = {});

/// k1 = k2 = k3 < 0: the density depends on x only through (mode . x)^2.
bool is_isotropic(const Bingham& b);

/// sample_isotropic pays off for k at or below this: there its acceptance (0.89 at -50, 0.99 at
/// -1000) outweighs its costlier candidates; nearer 0 the general exact sampler accepts more
/// (0.98 at -1) and is faster (bench_sampling BM_SampleIsotropic, bench/README.md).
inline constexpr double kIsotropicSamplerMaxKappa = -30;

/// Exact i.i.d. samples of an isotropic Bingham (K = k (1, 1, 1), k < 0; any V), the common process
/// noise of a moving object, by the dedicated sampler of sampling_simd.cpp: x = m o r with the angle part
/// of r from a Gamma(3/2) / uniform-on-S^3 mixture envelope, acceptance ~0.99 at k <= -1000 (the
/// general exact sampler's tends to 0.447). Its uniforms have 32 random bits (the general sampler's
/// 52): exact up to that discretization. Same block and stream rules as `sample` (its own draws:
/// the samples differ from `sample`'s for the same seed); options.method is not used. Throws
/// std::invalid_argument if `b` is not isotropic, and as `sample` does. No heap allocation.
SamplingSummary sample_isotropic(const Bingham& b, std::uint64_t seed, MutableQuaternionSpan<double> out,
                                 const SamplingOptions& options = {});

/// The envelope of sample_isotropic's sampler for one Bingham (sampling.cpp): the mode, lambda = -k,
/// the split s0 of the two pieces and the share of the Gamma piece (0: the uniform piece alone).
struct IsotropicEnvelope {
  std::array<double, 4> mode{1, 0, 0, 0};
  double lambda = 1;
  double s0 = 0;
  double gamma_share = 0;
};

/// sample_isotropic with its envelope computed once, for callers that draw many blocks of one
/// noise (the SMC prediction draws block by block in parallel tasks). sample() equals
/// sample_isotropic(b, ...) sample for sample.
class IsotropicSampler {
 public:
  /// Throws std::invalid_argument if `b` is not isotropic.
  explicit IsotropicSampler(const Bingham& b);
  /// As sample_isotropic (the same checks; no heap allocation).
  SamplingSummary sample(std::uint64_t seed, MutableQuaternionSpan<double> out, const SamplingOptions& options = {}) const;
  const IsotropicEnvelope& envelope() const { return envelope_; }

 private:
  IsotropicEnvelope envelope_;
};

/// Convenience: n samples in a new array.
QuaternionArray<double> sample(const Bingham& b, std::size_t n, std::uint64_t seed,
                               const SamplingOptions& options = {});

}  // namespace bmm
