// The weighted second moments (bmm/kernels/moments.hpp), compiled per SIMD target
// (kernels/internal/simd_dispatch.hpp); the tail goes through a zero-padded register.
#include "bmm/kernels/moments.hpp"

#include <xsimd/xsimd.hpp>

namespace bmm::BMM_SIMD_NS {
namespace {

using Batch = xsimd::batch<double>;
constexpr std::size_t kWidth = Batch::size;

}  // namespace

void accumulate_second_moments(QuaternionSpan<double> q, const double* f, SecondMomentSums& m) {
  const std::size_t n = q.size();
  std::array<Batch, 12> acc;
  acc.fill(Batch(0.0));
  std::size_t count = 0;
  auto body = [&](const Batch& w, const Batch& x, const Batch& y, const Batch& z, const Batch& c) {
    const Batch cw = c * w, cx = c * x, cy = c * y;
    acc[0] = xsimd::fma(cw, w, acc[0]);
    acc[1] = xsimd::fma(cw, x, acc[1]);
    acc[2] = xsimd::fma(cw, y, acc[2]);
    acc[3] = xsimd::fma(cw, z, acc[3]);
    acc[4] = xsimd::fma(cx, x, acc[4]);
    acc[5] = xsimd::fma(cx, y, acc[5]);
    acc[6] = xsimd::fma(cx, z, acc[6]);
    acc[7] = xsimd::fma(cy, y, acc[7]);
    acc[8] = xsimd::fma(cy, z, acc[8]);
    acc[9] = xsimd::fma(c * z, z, acc[9]);
    acc[10] += c;
    acc[11] = xsimd::fma(c, c, acc[11]);
  };
  std::size_t i = 0;
  for (; i + kWidth <= n; i += kWidth)
    body(Batch::load_unaligned(q.w.data() + i), Batch::load_unaligned(q.x.data() + i),
         Batch::load_unaligned(q.y.data() + i), Batch::load_unaligned(q.z.data() + i),
         Batch::load_unaligned(f + i));
  if (i < n) {
    alignas(64) double t[5][kWidth] = {};
    for (std::size_t j = 0; i + j < n; ++j) {
      t[0][j] = q.w[i + j];
      t[1][j] = q.x[i + j];
      t[2][j] = q.y[i + j];
      t[3][j] = q.z[i + j];
      t[4][j] = f[i + j];
    }
    body(Batch::load_aligned(t[0]), Batch::load_aligned(t[1]), Batch::load_aligned(t[2]),
         Batch::load_aligned(t[3]), Batch::load_aligned(t[4]));
  }
  for (std::size_t j = 0; j < n; ++j) count += f[j] > 0;
  alignas(64) double lanes[kWidth];
  for (int k = 0; k < 12; ++k) {
    acc[k].store_aligned(lanes);
    double sum = 0;
    for (std::size_t j = 0; j < kWidth; ++j) sum += lanes[j];  // fixed order: deterministic
    if (k < 10)
      m.s[k] += sum;
    else if (k == 10)
      m.weight += sum;
    else
      m.squares += sum;
  }
  m.count += count;
}

}  // namespace bmm::BMM_SIMD_NS
