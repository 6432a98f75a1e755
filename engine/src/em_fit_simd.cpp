// EM's E-step fused with the M-step's sums, one block (em_fit.cpp), compiled per SIMD target
// (kernels/internal/simd_dispatch.hpp).
#include "em.hpp"

#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace bmm::BMM_SIMD_NS {

using namespace fit_impl;

namespace {

using Batch = xsimd::batch<double>;
constexpr std::size_t kWidth = Batch::size;
/// EM skips exp(x) for registers with every x < -kExpCutoff (e^-50 = 2e-22 < eps / 2).
constexpr double kExpCutoff = 50;

}  // namespace

/// One block's E-step and the M-step's sums of it: per component its responsibility-weighted
/// moments (11 entries from out[11 c]), then the uniform component's responsibility sum and the
/// weighted log-likelihood.
// Longer than a screen: the E-step and the M-step's sums are one pass over the block's registers.
void em_e_step_block(EmWorkspace& work, const Source& src, std::size_t n, std::size_t b,
                     const std::vector<QuadraticFormCoefficients<double>>& coef, double log_u, bool has_uniform,
                     std::size_t stride) {
  const std::size_t K = coef.size();
  const std::size_t begin = b * kBlock, count = std::min(kBlock, n - begin);
  const std::size_t padded = (count + kWidth - 1) / kWidth * kWidth;
  EmWorkspace::Scratch& s = work.scratch.local();
  if (s.buffer.size() < K * kBlock) s.buffer.resize(K * kBlock);
  if (s.weight.size() < kBlock) s.weight.resize(kBlock);
  const QuaternionSpan<double> qb = src.q.subspan(begin, count);
  for (std::size_t c = 0; c < K; ++c) {
    double* l = s.buffer.data() + c * kBlock;
    bingham_log_density<double>(coef[c], qb, std::span<double>(l, count));
    std::fill(l + count, l + padded, 0.0);
  }
  for (std::size_t j = 0; j < count; ++j) s.weight[j] = src.weight(begin + j);
  std::fill(s.weight.begin() + static_cast<std::ptrdiff_t>(count),
            s.weight.begin() + static_cast<std::ptrdiff_t>(padded), 0.0);
  // Per lane: m = max_c e_c, p_c = exp(e_c - m), L = m + log sum p, r_c = w p_c / sum p.
  // A register whose e_c - m are all below -kExpCutoff gets p_c = 0 without the exp: the terms
  // would be < e^-50 = 2e-22, lost when added to sum p >= 1. Well separated components then
  // cost one exp per sample instead of one per component, and blocks a component does not
  // reach skip its moment sums.
  Batch ll(0.0), ru(0.0);
  const Batch lu(log_u), cutoff(-kExpCutoff);
  s.reached.assign(K, 0);
  for (std::size_t j = 0; j < padded; j += kWidth) {
    Batch m = lu;
    for (std::size_t c = 0; c < K; ++c) m = xsimd::max(m, Batch::load_aligned(s.buffer.data() + c * kBlock + j));
    const Batch pu = has_uniform ? xsimd::exp(lu - m) : Batch(0.0);
    Batch sum = pu;
    for (std::size_t c = 0; c < K; ++c) {
      double* l = s.buffer.data() + c * kBlock + j;
      const Batch d = Batch::load_aligned(l) - m;
      if (xsimd::any(d > cutoff)) {
        const Batch p = xsimd::exp(d);
        p.store_aligned(l);
        sum += p;
        s.reached[c] = 1;
      } else {
        Batch(0.0).store_aligned(l);
      }
    }
    const Batch w = Batch::load_aligned(s.weight.data() + j);
    ll = xsimd::fma(w, m + xsimd::log(sum), ll);
    const Batch scale = w / sum;
    for (std::size_t c = 0; c < K; ++c) {
      double* l = s.buffer.data() + c * kBlock + j;
      (Batch::load_aligned(l) * scale).store_aligned(l);
    }
    ru = xsimd::fma(pu, scale, ru);
  }
  double* out = work.block_sums.data() + b * stride;
  for (std::size_t c = 0; c < K; ++c) {
    if (!s.reached[c]) continue;  // all of this block's r_c are 0: its sums stay 0
    Moments mo;
    accumulate_moments(qb, s.buffer.data() + c * kBlock, mo);
    out[11 * c] = mo.weight;
    std::copy(mo.s.begin(), mo.s.end(), out + 11 * c + 1);
  }
  alignas(64) double lanes[2][kWidth];
  ru.store_aligned(lanes[0]);
  ll.store_aligned(lanes[1]);
  for (std::size_t j = 0; j < kWidth; ++j) {
    out[11 * K] += lanes[0][j];
    out[11 * K + 1] += lanes[1][j];
  }
}

}  // namespace bmm::BMM_SIMD_NS
