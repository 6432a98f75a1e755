// SIMD body of the batch Bingham log-density (formula and numeric contract in
// bmm/kernels/bingham_kernel.hpp).

#include "bmm/kernels/bingham_kernel.hpp"

#include "simd_block.hpp"

namespace bmm {

template <class T>
void bingham_log_density(const QuadraticFormCoefficients<T>& coefficients,
                         std::type_identity_t<QuaternionSpan<T>> q,
                         std::type_identity_t<std::span<T>> out) {
  using B = simd::Batch<T>;
  constexpr const char* f = "bingham_log_density";
  const std::size_t n = simd::checked_size<T>(f, "q", q);
  simd::check_size(f, "out", out.size(), "q", n);
  const std::array<const T*, 4> in = {q.w.data(), q.x.data(), q.y.data(), q.z.data()};
  const std::array<const char*, 4> in_names = {"q.w", "q.x", "q.y", "q.z"};
  for (std::size_t k = 0; k < 4; ++k)
    simd::check_overlap(f, "out", out.data(), in_names[k], in[k], n);

  const T* c = coefficients.c;
  // Grouped by the first variable (a Horner form of the quadratic):
  //   q^T A q = w (c0 w + 2c4 x + 2c5 y + 2c6 z) + x (c1 x + 2c7 y + 2c8 z) + y (c2 y + 2c9 z) + c3
  //   z^2
  // Doubling the cross coefficients is exact in binary floating point.
  const B c0(c[0]), c1(c[1]), c2(c[2]), c3(c[3]);
  const B c4(2 * c[4]), c5(2 * c[5]), c6(2 * c[6]), c7(2 * c[7]), c8(2 * c[8]), c9(2 * c[9]);
  const B offset(coefficients.offset);
  const std::array<T, 4> pad = {1, 0, 0, 0};
  simd::for_each_block<T, 4, 1>(
      n, in, pad, {out.data()}, [&](const std::array<B, 4>& x, std::array<B, 1>& o) {
        const B& w = x[0];
        const B& qx = x[1];
        const B& qy = x[2];
        const B& qz = x[3];
        const B rw = xsimd::fma(c6, qz, xsimd::fma(c5, qy, xsimd::fma(c4, qx, c0 * w)));
        const B rx = xsimd::fma(c8, qz, xsimd::fma(c7, qy, c1 * qx));
        const B ry = xsimd::fma(c9, qz, c2 * qy);
        const B rz = xsimd::fma(c3 * qz, qz, offset);
        o[0] = xsimd::fma(w, rw, xsimd::fma(qx, rx, xsimd::fma(qy, ry, rz)));
      });
}

template void bingham_log_density<float>(const QuadraticFormCoefficients<float>&,
                                         std::type_identity_t<QuaternionSpan<float>>,
                                         std::type_identity_t<std::span<float>>);
template void bingham_log_density<double>(const QuadraticFormCoefficients<double>&,
                                          std::type_identity_t<QuaternionSpan<double>>,
                                          std::type_identity_t<std::span<double>>);

}  // namespace bmm
