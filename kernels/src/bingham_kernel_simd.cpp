// SIMD body of the batch Bingham log-density (formula and numeric contract in
// bmm/kernels/bingham_kernel.hpp).

#include "bmm/kernels/bingham_kernel.hpp"

#include "bingham_kernel_instances.hpp"

#include "simd_block.hpp"
#include "simd_rows.hpp"

#include <functional>
#include <stdexcept>

namespace bmm::BMM_SIMD_NS {
namespace {

/// The coefficients broadcast to registers, and q^T A q - log F on them.
template <class T>
struct QuadraticForm {
  using B = simd::Batch<T>;
  B c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, offset;

  // Doubling the cross coefficients is exact in binary floating point.
  explicit QuadraticForm(const QuadraticFormCoefficients<T>& k)
      : c0(k.c[0]), c1(k.c[1]), c2(k.c[2]), c3(k.c[3]), c4(2 * k.c[4]), c5(2 * k.c[5]), c6(2 * k.c[6]),
        c7(2 * k.c[7]), c8(2 * k.c[8]), c9(2 * k.c[9]), offset(k.offset) {}

  // Grouped by the first variable (a Horner form of the quadratic):
  //   q^T A q = w (c0 w + 2c4 x + 2c5 y + 2c6 z) + x (c1 x + 2c7 y + 2c8 z) + y (c2 y + 2c9 z) + c3 z^2
  B operator()(const B& w, const B& qx, const B& qy, const B& qz) const {
    const B rw = xsimd::fma(c6, qz, xsimd::fma(c5, qy, xsimd::fma(c4, qx, c0 * w)));
    const B rx = xsimd::fma(c8, qz, xsimd::fma(c7, qy, c1 * qx));
    const B ry = xsimd::fma(c9, qz, c2 * qy);
    const B rz = xsimd::fma(c3 * qz, qz, offset);
    return xsimd::fma(w, rw, xsimd::fma(qx, rx, xsimd::fma(qy, ry, rz)));
  }
};

}  // namespace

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

  const QuadraticForm<T> form(coefficients);
  const std::array<T, 4> pad = {1, 0, 0, 0};
  simd::for_each_block<T, 4, 1>(n, in, pad, {out.data()}, [&](const std::array<B, 4>& x, std::array<B, 1>& o) {
    o[0] = form(x[0], x[1], x[2], x[3]);
  });
}

template <class T>
bool bingham_log_density_rows(const QuadraticFormCoefficients<T>& coefficients, const T* rows,
                              std::type_identity_t<std::span<T>> out) {
  using B = simd::Batch<T>;
  const std::size_t n = out.size();
  const std::less<const T*> before;  // total order even for unrelated arrays
  if (n > 0 && before(out.data(), rows + 4 * n) && before(rows, out.data() + n))
    throw std::invalid_argument("bmm::bingham_log_density_rows: output 'out' overlaps the input 'rows'");
  const QuadraticForm<T> form(coefficients);
  auto inside = B(T(0)) == B(T(0));
  simd::for_each_row_block<T, 1>(n, rows, {out.data()}, [&](const simd::Components<T>& x, std::array<B, 1>& o) {
    inside = inside && simd::unit_band<T>(x);
    o[0] = form(x[0], x[1], x[2], x[3]);
  });
  return xsimd::all(inside);
}

BMM_INSTANTIATE_BINGHAM_KERNEL(float)
BMM_INSTANTIATE_BINGHAM_KERNEL(double)

}  // namespace bmm::BMM_SIMD_NS
