// The samplers' SIMD bodies (Metropolis-Hastings, exact rejection, isotropic; contracts in
// bmm/models/sampling.hpp), compiled per SIMD target (kernels/internal/simd_dispatch.hpp); the checks
// and the forwarding are in sampling.cpp.
#include "bmm/models/sampling.hpp"

#include "simd_random.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace bmm::BMM_SIMD_NS {

namespace {

using Arch = xsimd::default_arch;
using D = xsimd::batch<double, Arch>;
using Rng = simd::Pcg32Batch<Arch>;
constexpr std::size_t W = D::size;
static_assert(kSamplingLanes % W == 0 && kSamplingLanes <= 32,
              "the lane count must be a whole number of registers (and fit the 32-bit lane mask)");
static_assert(xsimd::batch<std::uint64_t, Arch>::size == W);
// Registers per block: the lane count is fixed (not the register width), so the stream mapping
// is the same on SSE2, AVX2 and AVX-512 builds and their samples agree to the last bits (FMA
// contraction differs), unless such a last-bit difference flips an accept decision (~1e-16 per
// candidate), which reorders the rest of that block.
constexpr std::size_t R = kSamplingLanes / W;

struct BlockCounts {
  std::uint64_t proposals = 0;
  std::uint64_t accepted = 0;
};

/// The block's generators: register r holds lanes r W .. r W + W - 1, lane j the pcg32 stream
/// (first_stream + block) kSamplingLanes + j.
std::array<Rng, R> block_generators(std::uint64_t seed, std::uint64_t block) {
  std::array<Rng, R> rng;
  for (std::size_t r = 0; r < R; ++r) rng[r] = Rng(seed, block * kSamplingLanes + r * W);
  return rng;
}

/// V broadcast once per block: q = V c for a register of eigenbasis coordinates.
struct Rotation {
  std::array<D, 16> v;  // v[4 r + i] = V(r, i)
  explicit Rotation(const Eigen::Matrix4d& V) {
    for (int r = 0; r < 4; ++r)
      for (int i = 0; i < 4; ++i) v[4 * r + i] = D(V(r, i));
  }
  std::array<D, 4> operator()(const std::array<D, 4>& c) const {
    std::array<D, 4> q;
    for (int r = 0; r < 4; ++r)
      q[r] = xsimd::fma(v[4 * r + 3], c[3],
                        xsimd::fma(v[4 * r + 2], c[2], xsimd::fma(v[4 * r + 1], c[1], v[4 * r] * c[0])));
    return q;
  }
};

/// Every lane mask below fits 32 bits (kSamplingLanes <= 32).
constexpr std::uint32_t low_bits(std::size_t count) {
  return count >= 32 ? ~std::uint32_t{0} : (std::uint32_t{1} << count) - 1u;
}

/// The lowest k set bits of `bits` (all of them if it has fewer).
std::uint32_t first_set_bits(std::uint32_t bits, std::size_t k) {
  std::uint32_t kept = 0;
  for (; k > 0 && bits != 0; --k) {
    kept |= bits & (~bits + 1u);  // lowest set bit
    bits &= bits - 1u;
  }
  return kept;
}

/// Appends the lanes set in `lanes` (bit j = lane j of the register), in lane order, at
/// out[filled ...]; the caller guarantees filled + popcount(lanes) <= out.size(). All lanes: W plain
/// stores per coordinate. Otherwise, AVX-512: one
/// simd::compress_store (vcompresspd and a full-width store) per coordinate when the register fits
/// in the span (lanes beyond the count are overwritten by later rounds or lie before the block's end,
/// never past it); otherwise, and on other targets, lane by lane.
void store_lanes(const std::array<D, 4>& q, std::uint32_t lanes, const MutableQuaternionSpan<double>& out,
                 std::size_t filled) {
  double* const dst[4] = {out.w.data(), out.x.data(), out.y.data(), out.z.data()};
  if (lanes == (1u << W) - 1u && filled + W <= out.size()) {  // all accepted: plain stores
    for (int i = 0; i < 4; ++i) q[i].store_unaligned(dst[i] + filled);
    return;
  }
  if constexpr (simd::has_compress_store<Arch>) {
    if (filled + W <= out.size()) {
      for (int i = 0; i < 4; ++i) simd::compress_store(q[i], lanes, dst[i] + filled);
      return;
    }
  }
  alignas(64) double buffer[4][W];
  for (int i = 0; i < 4; ++i) q[i].store_aligned(buffer[i]);
  while (lanes != 0) {
    const int j = std::countr_zero(lanes);
    lanes &= lanes - 1u;
    for (int i = 0; i < 4; ++i) dst[i][filled] = buffer[i][j];
    ++filled;
  }
}

/// A rejection round: appends the accepted lanes of `x` at out[filled ...] and counts the round's
/// candidates. If the block completes here only the first out.size() - filled accepted lanes are
/// kept, and the candidates are counted up to the last of them.
void keep_accepted(const std::array<D, 4>& x, const xsimd::batch_bool<double, Arch>& accept,
                   const MutableQuaternionSpan<double>& out, std::size_t& filled, std::uint64_t& proposals) {
  std::uint32_t lanes = simd::lane_bits<Arch>(accept);
  std::size_t used = W;
  if (static_cast<std::size_t>(std::popcount(lanes)) >= out.size() - filled) {
    lanes = first_set_bits(lanes, out.size() - filled);
    used = static_cast<std::size_t>(std::bit_width(lanes));
  }
  store_lanes(x, lanes, out, filled);
  filled += static_cast<std::size_t>(std::popcount(lanes));
  proposals += used;
}

// --- Glover's independence Metropolis-Hastings -------------------------------------------------
//
// In the eigenbasis the proposal is c' = y / |y|, y_i = sqrt(m_i) w_i with w uniform on S^3 (the
// direction of sqrt(m) * z, z ~ N(0, I), is that of sqrt(m) * (z / |z|)). Then
//   x^T S^-1 x = sum_i c_i'^2 / m_i = sum_i w_i^2 / |y|^2 = 1 / |y|^2,
// so with g(x) ∝ (x^T S^-1 x)^-2 = |y|^4 and L(c) = sum_i k_i c_i^2 the ratio is
//   B(x') g(x) / (B(x) g(x')) = exp(L(c') - L(c)) (|y|^2 / |y'|^2)^2,
// accepted iff U |y'|^4 < exp(L(c') - L(c)) |y|^4 (no log, no division; exp overflow to +inf
// accepts and underflow to 0 rejects, both correct since U |y'|^4 is finite and positive).
// Every step draws the proposal (three uniforms) and U, in that order, in every lane.
struct MetropolisSetup {
  Eigen::Matrix4d V;
  std::array<double, 4> kappa;  // k1, k2, k3, k4 = 0
  std::array<double, 4> m;      // moments, the ACG scatter's eigenvalues
};

MetropolisSetup metropolis_setup(const Bingham& b) {
  MetropolisSetup s;
  s.V = b.basis();
  s.kappa = {b.kappa()[0], b.kappa()[1], b.kappa()[2], 0.0};
  const Eigen::Vector4d& m = b.moments();
  for (int i = 0; i < 4; ++i) s.m[i] = m[i];
  return s;
}

/// lanes chains, interleaved: sample i of the block is chain i mod L after its (i / L + 1)-th
/// thinning interval. Counts only the steps of chains (and rounds) whose states are kept.
BlockCounts metropolis_block(const MetropolisSetup& s, const SamplingOptions& options,
                             std::array<Rng, R>& rng, const MutableQuaternionSpan<double>& out) {
  const std::size_t n = out.size();
  const Rotation rotate(s.V);
  const std::array<D, 4> k = {D(s.kappa[0]), D(s.kappa[1]), D(s.kappa[2]), D(s.kappa[3])};
  const std::array<D, 4> m = {D(s.m[0]), D(s.m[1]), D(s.m[2]), D(s.m[3])};
  const std::array<D, 4> sqrt_m = {xsimd::sqrt(m[0]), xsimd::sqrt(m[1]), xsimd::sqrt(m[2]),
                                   xsimd::sqrt(m[3])};
  // Chain state per lane: coordinates c, L(c), |y|^2 (at the mode e4: L = 0, |y|^2 = m4).
  std::array<std::array<D, 4>, R> c;
  std::array<D, R> log_bingham, y2;
  for (std::size_t r = 0; r < R; ++r) {
    c[r] = {D(0.0), D(0.0), D(0.0), D(1.0)};
    log_bingham[r] = D(0.0);
    y2[r] = m[3];
  }

  std::uint64_t accepted = 0;
  const auto step_all = [&](std::uint32_t counted) {
    for (std::size_t r = 0; r < R; ++r) {
      const simd::Sphere3Point<Arch> w = simd::sphere3(rng[r]);
      const D u = simd::uniform(rng[r]);
      const std::array<D, 4> w2 = {w.rho * w.cos1 * w.cos1, w.rho * w.sin1 * w.sin1,
                                   w.one_minus_rho * w.cos2 * w.cos2,
                                   w.one_minus_rho * w.sin2 * w.sin2};
      const D yy0 = m[0] * w2[0], yy1 = m[1] * w2[1], yy2 = m[2] * w2[2], yy3 = m[3] * w2[3];
      const D y2_new = (yy0 + yy1) + (yy2 + yy3);
      const D inv_y2 = D(1.0) / y2_new;
      const D log_bingham_new = xsimd::fma(k[0], yy0, xsimd::fma(k[1], yy1, k[2] * yy2)) * inv_y2;
      const auto accept = u * (y2_new * y2_new) <
                          xsimd::exp(log_bingham_new - log_bingham[r]) * (y2[r] * y2[r]);
      const D a = xsimd::sqrt(w.rho * inv_y2), b = xsimd::sqrt(w.one_minus_rho * inv_y2);
      const std::array<D, 4> c_new = {sqrt_m[0] * w.cos1 * a, sqrt_m[1] * w.sin1 * a,
                                      sqrt_m[2] * w.cos2 * b, sqrt_m[3] * w.sin2 * b};
      for (int i = 0; i < 4; ++i) c[r][i] = xsimd::select(accept, c_new[i], c[r][i]);
      log_bingham[r] = xsimd::select(accept, log_bingham_new, log_bingham[r]);
      y2[r] = xsimd::select(accept, y2_new, y2[r]);
      accepted += static_cast<std::uint64_t>(
          std::popcount(simd::lane_bits<Arch>(accept) & (counted >> (r * W)) & low_bits(W)));
    }
  };

  const std::size_t chains = std::min(n, kSamplingLanes);
  for (int i = 0; i < options.burn_in; ++i) step_all(low_bits(chains));
  alignas(64) double buffer[4][kSamplingLanes];
  for (std::size_t base = 0; base < n; base += kSamplingLanes) {
    const std::size_t count = std::min(kSamplingLanes, n - base);
    for (int t = 0; t < options.thinning; ++t) step_all(low_bits(count));
    for (std::size_t r = 0; r < R; ++r) {
      const std::array<D, 4> q = rotate(c[r]);
      if (count == kSamplingLanes) {
        q[0].store_unaligned(out.w.data() + base + r * W);
        q[1].store_unaligned(out.x.data() + base + r * W);
        q[2].store_unaligned(out.y.data() + base + r * W);
        q[3].store_unaligned(out.z.data() + base + r * W);
      } else {
        for (int i = 0; i < 4; ++i) q[i].store_aligned(buffer[i] + r * W);
      }
    }
    if (count != kSamplingLanes) {
      for (std::size_t j = 0; j < count; ++j) {
        out.w[base + j] = buffer[0][j];
        out.x[base + j] = buffer[1][j];
        out.y[base + j] = buffer[2][j];
        out.z[base + j] = buffer[3][j];
      }
    }
  }
  BlockCounts counts;
  counts.proposals = static_cast<std::uint64_t>(chains) * static_cast<std::uint64_t>(options.burn_in) +
                     static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(options.thinning);
  counts.accepted = accepted;
  return counts;
}

// --- Kent, Ganeiber & Mardia exact rejection sampler -------------------------------------------
//
// Target f*(x) = exp(-x^T Lambda x), envelope g*(x) = (x^T Omega x)^-2 with Omega = I + 2 Lambda / b;
// f* <= M* g* with M* = e^{-(4-b)/2} (4/b)^2, so x is accepted with probability
// f* / (M* g*) = exp(-t + (4-b)/2) ((b + 2t)/4)^2, t = x^T Lambda x (KGM 2018, sec. 4).
// The ACG(Omega) candidate is x = y / |y|, y = Omega^-1/2 w with w uniform on S^3 (as above, the
// direction is all that matters), so with sd_i = Omega_ii^-1/2 and w = (sqrt(rho) cos1, ...):
//   |y|^2 = rho (sd1^2 cos1^2 + sd2^2 sin1^2) + (1 - rho)(sd3^2 cos2^2 + sd4^2 sin2^2),
//   t = sum_i lambda_i y_i^2 / |y|^2, accepted iff U < exp((4-b)/2 - t) ((b + 2t)/4)^2
// (exp underflow only below e^-700, where the true probability is < 1e-290: rejected). Each
// candidate draws rho, u1, u2 then U in every lane; accepted lanes go to the output in lane order.
struct ExactSetup {
  Eigen::Matrix4d V;
  std::array<double, 4> lambda;  // -k_i >= 0, lambda_4 = 0
  std::array<double, 4> sd;      // 1 / sqrt(1 + 2 lambda_i / b)
  double b = 4.0;
};

/// The b in [1, 4] with sum_{i=1..4} 1 / (b + 2 lambda_i) = 1, the envelope that maximizes the
/// acceptance rate. h(b) = sum 1/(b + 2 lambda_i) - 1 is convex and decreasing with h(1) >= 0 >= h(4),
/// so Newton from b = 1 climbs monotonically to the root; the bracket guards against rounding.
double envelope_parameter(const std::array<double, 4>& lambda) {
  if (std::all_of(lambda.begin(), lambda.end(), [](double l) { return l == 0.0; })) return 4.0;
  double lo = 1.0, hi = 4.0, b = 1.0;
  for (int iteration = 0; iteration < 200; ++iteration) {
    double h = -1.0, dh = 0.0;
    for (double l : lambda) {
      const double r = 1.0 / (b + 2.0 * l);
      h += r;
      dh -= r * r;
    }
    if (h > 0.0) lo = b; else hi = b;
    if (h == 0.0) break;
    double next = b - h / dh;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    if (std::abs(next - b) <= 1e-15 * b) {
      b = next;
      break;
    }
    b = next;
  }
  return b;
}

ExactSetup exact_setup(const Bingham& bingham) {
  ExactSetup s;
  s.V = bingham.basis();
  for (int i = 0; i < 3; ++i) s.lambda[i] = -bingham.kappa()[i];
  s.lambda[3] = 0.0;
  s.b = envelope_parameter(s.lambda);
  for (int i = 0; i < 4; ++i) s.sd[i] = 1.0 / std::sqrt(1.0 + 2.0 * s.lambda[i] / s.b);
  return s;
}

/// Fills `out`; proposals count the candidates in lane order up to the one that filled the block
/// (later lanes of the last round are drawn but unused, so the count is that of a sequential
/// sampler reading the lanes in order: the acceptance estimate stays unbiased).
BlockCounts exact_block(const ExactSetup& s, std::array<Rng, R>& rng,
                        const MutableQuaternionSpan<double>& out) {
  const std::size_t n = out.size();
  const Rotation rotate(s.V);
  const std::array<D, 4> lambda = {D(s.lambda[0]), D(s.lambda[1]), D(s.lambda[2]), D(s.lambda[3])};
  const std::array<D, 4> sd = {D(s.sd[0]), D(s.sd[1]), D(s.sd[2]), D(s.sd[3])};
  const std::array<D, 4> sd2 = {sd[0] * sd[0], sd[1] * sd[1], sd[2] * sd[2], sd[3] * sd[3]};
  const D offset(0.5 * (4.0 - s.b)), b(s.b), quarter(0.25), two(2.0);

  std::size_t filled = 0;
  std::uint64_t proposals = 0;
  while (filled < n) {
    for (std::size_t r = 0; r < R && filled < n; ++r) {
      const simd::Sphere3Point<Arch> w = simd::sphere3(rng[r]);
      const D u = simd::uniform(rng[r]);
      const D yy0 = sd2[0] * (w.rho * w.cos1 * w.cos1), yy1 = sd2[1] * (w.rho * w.sin1 * w.sin1);
      const D yy2 = sd2[2] * (w.one_minus_rho * w.cos2 * w.cos2),
              yy3 = sd2[3] * (w.one_minus_rho * w.sin2 * w.sin2);
      const D y2 = (yy0 + yy1) + (yy2 + yy3);
      const D inv_y2 = D(1.0) / y2;
      // lambda_4 = 0: three terms.
      const D t = xsimd::fma(lambda[0], yy0, xsimd::fma(lambda[1], yy1, lambda[2] * yy2)) * inv_y2;
      const D ratio = xsimd::fma(two, t, b) * quarter;
      const auto accept = u < xsimd::exp(offset - t) * (ratio * ratio);
      const D a = xsimd::sqrt(w.rho * inv_y2), c = xsimd::sqrt(w.one_minus_rho * inv_y2);
      const std::array<D, 4> x = {sd[0] * w.cos1 * a, sd[1] * w.sin1 * a, sd[2] * w.cos2 * c,
                                  sd[3] * w.sin2 * c};
      keep_accepted(rotate(x), accept, out, filled, proposals);
    }
  }
  return {proposals, static_cast<std::uint64_t>(n)};
}

// --- isotropic Bingham, K = k (1, 1, 1): a dedicated exact sampler -----------------------------------
//
// The density depends on x only through s = 1 - (m . x)^2 (m the mode): B(x) ∝ exp(-lambda s),
// lambda = -k > 0. Sampled as x = m o r, r = (sqrt(1 - s), sqrt(s) n) with n uniform on S^2 and s
// from its density on [0, 1] (w.r.t. ds and n; uniform x on S^3 has s ~ Beta(3/2, 1/2)):
//   t(s) = s^1/2 (1 - s)^-1/2 e^{-lambda s}.
// Envelope E = E_A + E_B >= t, a two-piece mixture proposal:
//   E_A(s) = M s^1/2 e^{-lambda s} on [0, inf), M = (1 - s0)^-1/2  (covers t on [0, s0]),
//            i.e. s ~ Gamma(3/2, lambda), mass M Gamma(3/2) lambda^-3/2;
//   E_B(s) = e^{-lambda s0} s^1/2 (1 - s)^-1/2 on [0, 1]  (covers t on (s0, 1]),
//            i.e. r uniform on S^3, mass e^{-lambda s0} B(3/2, 1/2) = e^{-lambda s0} pi / 2;
// with total mass Z = mass_A + mass_B. s0 minimizes Z (acceptance ~0.99 for lambda >= 1000); where the
// uniform piece alone (s0 = 0: accepted with e^{-lambda s}) has less mass, it is used alone (small
// lambda). Piece A's Gamma(3/2) is Gamma(2) Beta(3/2, 1/2) (beta-gamma algebra): lambda s = G (1 - y_w^2)
// with G ~ Gamma(2) (-log of two uniforms' product) and y uniform on S^3, whose vector part then has
// the direction n; so sqrt(s) n = sqrt(G / lambda) y_vec.
// Piece B takes r = y itself (w >= 0). The piece is chosen by U_a (A iff U_a < mass_A / (mass_A +
// mass_B), and then U_a / that share is uniform on (0, 1) and goes into G). A candidate accepts on
// its own piece's side of s0 only: A on [0, s0] with t / E_A, B on (s0, 1] with t / E_B (the proposal
// density is (E_A + E_B) / Z either way, so the accepted one is t / Z, the acceptance that of the
// summed envelope, and A's test needs no exp). Each candidate draws y (rho, u1, u2), U_a, U_b and U,
// in that order, in every lane, each a 32-bit uniform (simd::uniform32, one generator step): the law
// is exact up to that discretization of the six uniforms (cells of 2^-32).
BlockCounts isotropic_block(const IsotropicEnvelope& s, std::array<Rng, R>& rng, const MutableQuaternionSpan<double>& out) {
  const std::size_t n = out.size();
  const D lambda(s.lambda), inv_lambda(1 / s.lambda), s0(s.s0), cap(1 - s.s0), share(s.gamma_share),
      log_share(s.gamma_share > 0 ? std::log(s.gamma_share) : 0.0), one(1.0), zero(0.0);
  const std::array<D, 4> mode = {D(s.mode[0]), D(s.mode[1]), D(s.mode[2]), D(s.mode[3])};
  std::size_t filled = 0;
  std::uint64_t proposals = 0;
  while (filled < n) {
    for (std::size_t r = 0; r < R && filled < n; ++r) {
      const D rho = simd::uniform32(rng[r]), u1 = simd::uniform32(rng[r]), u2 = simd::uniform32(rng[r]);
      const simd::Sphere3Point<Arch> y = simd::sphere3_from_uniforms<Arch>(rho, u1, u2);
      const D ua = simd::uniform32(rng[r]), ub = simd::uniform32(rng[r]), u = simd::uniform32(rng[r]);
      const D one_minus_yw2 = xsimd::fma(y.rho * y.sin1, y.sin1, y.one_minus_rho);  // 1 - y_w^2
      // The piece from U_a: A if U_a < share, and then U_a / share is uniform again (G uses it).
      const auto gamma_piece = ua < share;
      // Piece A scales y's vector part by sqrt(G / lambda), G = -log(U_a / share U_b) ~ Gamma(2);
      // piece B keeps y.
      const D scale2 = xsimd::select(gamma_piece, (log_share - xsimd::log(ua * ub)) * inv_lambda, one);
      const D sv = scale2 * one_minus_yw2;
      const D a = xsimd::sqrt(scale2 * y.rho), c = xsimd::sqrt(scale2 * y.one_minus_rho);
      const D rw = xsimd::select(gamma_piece, xsimd::sqrt(xsimd::max(one - sv, zero)), xsimd::abs(a * y.cos1));
      // A: U < t / E_A = sqrt((1 - s0) / (1 - s)) on [0, s0]; B: U < t / E_B = e^{-lambda (s - s0)} on (s0, 1].
      auto accept = gamma_piece & (sv <= s0) & (u * u * (one - sv) < cap);
      if (const auto uniform_piece = !gamma_piece; xsimd::any(uniform_piece))
        accept = accept | (uniform_piece & (sv > s0) & (u < xsimd::exp(lambda * (s0 - sv))));
      // x = m o r, r = (rw, a sin1, c cos2, c sin2): the Hamilton product with the mode on the left.
      const D r1 = a * y.sin1, r2 = c * y.cos2, r3 = c * y.sin2;
      const std::array<D, 4> x = {
          xsimd::fma(mode[0], rw, -xsimd::fma(mode[1], r1, xsimd::fma(mode[2], r2, mode[3] * r3))),
          xsimd::fma(mode[0], r1, xsimd::fma(mode[1], rw, xsimd::fms(mode[2], r3, mode[3] * r2))),
          xsimd::fma(mode[0], r2, xsimd::fma(mode[2], rw, xsimd::fms(mode[3], r1, mode[1] * r3))),
          xsimd::fma(mode[0], r3, xsimd::fma(mode[3], rw, xsimd::fms(mode[1], r2, mode[2] * r1)))};
      keep_accepted(x, accept, out, filled, proposals);
    }
  }
  return {proposals, static_cast<std::uint64_t>(n)};
}

template <class Setup, class BlockFunction>
SamplingSummary run_blocks(const Setup& setup, std::uint64_t seed,
                           const MutableQuaternionSpan<double>& out, const SamplingOptions& options,
                           BlockFunction block_function) {
  const std::size_t n = out.size();
  const std::size_t n_blocks = n == 0 ? 0 : (n - 1) / options.block_size + 1;  // no wrap-around for a huge block_size
  // Integer sums: the totals do not depend on the order in which blocks finish, and no per-call
  // buffer is needed (the call allocates nothing).
  std::atomic<std::uint64_t> proposals{0}, accepted{0};
  const auto run = [&](const tbb::blocked_range<std::size_t>& range) {
    BlockCounts sum;
    for (std::size_t block = range.begin(); block != range.end(); ++block) {
      const std::size_t begin = block * options.block_size;
      const std::size_t count = std::min(options.block_size, n - begin);
      std::array<Rng, R> rng = block_generators(seed, options.first_stream + block);
      const BlockCounts c = block_function(setup, rng, out.subspan(begin, count));
      sum.proposals += c.proposals;
      sum.accepted += c.accepted;
    }
    proposals.fetch_add(sum.proposals, std::memory_order_relaxed);
    accepted.fetch_add(sum.accepted, std::memory_order_relaxed);
  };
  const tbb::blocked_range<std::size_t> all(0, n_blocks);
  if (n_blocks <= 1) {
    run(all);  // nothing to share: skip the scheduler
  } else {
    tbb::parallel_for(all, run);
  }
  SamplingSummary summary;
  summary.method = options.method;
  summary.samples = n;
  summary.blocks = n_blocks;
  summary.proposals = proposals.load();
  summary.accepted = accepted.load();
  return summary;
}

}  // namespace

SamplingSummary sample_blocks(const Bingham& b, std::uint64_t seed, const MutableQuaternionSpan<double>& out,
                              const SamplingOptions& options) {
  if (options.method == SamplingMethod::metropolis_hastings) {
    return run_blocks(metropolis_setup(b), seed, out, options,
                      [&options](const MetropolisSetup& s, std::array<Rng, R>& rng,
                                 const MutableQuaternionSpan<double>& block_out) {
                        return metropolis_block(s, options, rng, block_out);
                      });
  }
  return run_blocks(exact_setup(b), seed, out, options,
                    [](const ExactSetup& s, std::array<Rng, R>& rng,
                       const MutableQuaternionSpan<double>& block_out) {
                      return exact_block(s, rng, block_out);
                    });
}

SamplingSummary sample_isotropic_blocks(const IsotropicEnvelope& envelope, std::uint64_t seed,
                                        const MutableQuaternionSpan<double>& out, const SamplingOptions& options) {
  return run_blocks(envelope, seed, out, options,
                    [](const IsotropicEnvelope& s, std::array<Rng, R>& rng, const MutableQuaternionSpan<double>& block_out) {
                      return isotropic_block(s, rng, block_out);
                    });
}

}  // namespace bmm::BMM_SIMD_NS
