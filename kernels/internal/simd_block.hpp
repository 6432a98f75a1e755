#pragma once
// Private to the kernels layer: the one loop every SIMD kernel runs, and the argument checks they
// share. xsimd is included here and in the kernel .cpp files only, never in a public header.
#include "bmm/kernels/soa.hpp"

#include <xsimd/xsimd.hpp>

#include <array>
#include <cstddef>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>

namespace bmm::simd {

/// The register type for the architecture the library is compiled for (e.g. AVX-512 with
/// -march=native on an AVX-512 host, SSE2 on plain x86-64).
template <class T>
using Batch = xsimd::batch<T>;

/// Runs `kernel(const std::array<Batch,NIn>& in, std::array<Batch,NOut>& out)` over n elements:
/// whole registers straight from and to memory (unaligned loads: spans may start anywhere), then
/// the remaining n % width elements through a padded local copy, so the tail takes the same
/// instructions (and has the same rounding) as the body. `pad` fills the unused lanes with
/// harmless values (e.g. the identity quaternion) so no lane computes 0/0.
///
/// Every input register of a block is loaded before any output of that block is stored, and lane
/// j of an output depends on lane j of the inputs only: an output array may therefore be
/// identical to an input array (in-place), though not partially overlap it.
template <class T, std::size_t NIn, std::size_t NOut, class Kernel>
inline void for_each_block(std::size_t n, const std::array<const T*, NIn>& in,
                           const std::array<T, NIn>& pad, const std::array<T*, NOut>& out,
                           Kernel&& kernel) {
  using B = Batch<T>;
  constexpr std::size_t W = B::size;
  std::array<B, NIn> x;
  std::array<B, NOut> y;
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    for (std::size_t k = 0; k < NIn; ++k) x[k] = B::load_unaligned(in[k] + i);
    kernel(x, y);
    for (std::size_t k = 0; k < NOut; ++k) y[k].store_unaligned(out[k] + i);
  }
  if (i == n) return;
  const std::size_t r = n - i;
  alignas(64) T buffer_in[NIn][W];
  alignas(64) T buffer_out[NOut][W];
  for (std::size_t k = 0; k < NIn; ++k) {
    for (std::size_t j = 0; j < W; ++j) buffer_in[k][j] = j < r ? in[k][i + j] : pad[k];
    x[k] = B::load_aligned(buffer_in[k]);
  }
  kernel(x, y);
  for (std::size_t k = 0; k < NOut; ++k) {
    y[k].store_aligned(buffer_out[k]);
    for (std::size_t j = 0; j < r; ++j) out[k][i + j] = buffer_out[k][j];
  }
}

/// Throws std::invalid_argument unless the four component spans of `q` have one size; returns it.
template <class T, class View>
std::size_t checked_size(const char* function, const char* name, const View& q) {
  const std::size_t n = q.w.size();
  if (q.x.size() != n || q.y.size() != n || q.z.size() != n)
    throw std::invalid_argument(std::string("bmm::") + function + ": quaternion view '" + name +
                                "' has component sizes w=" + std::to_string(q.w.size()) + " x=" +
                                std::to_string(q.x.size()) + " y=" + std::to_string(q.y.size()) +
                                " z=" + std::to_string(q.z.size()) + " (expected all equal)");
  return n;
}

/// Throws std::invalid_argument unless `size` (of the argument `name`) equals `expected`, the size
/// of the argument `reference`.
inline void check_size(const char* function, const char* name, std::size_t size,
                       const char* reference, std::size_t expected) {
  if (size != expected)
    throw std::invalid_argument(std::string("bmm::") + function + ": '" + name + "' has " +
                                std::to_string(size) + " elements, expected " +
                                std::to_string(expected) + " (the size of '" + reference + "')");
}

/// Throws std::invalid_argument if the output array [out, out + n) partially overlaps the input
/// array [in, in + n): identical (in place) and disjoint are both fine.
template <class T>
void check_overlap(const char* function, const char* out_name, const T* out, const char* in_name,
                   const T* in, std::size_t n) {
  if (n == 0 || out == in) return;
  const std::less<const T*> before;  // total order even for unrelated arrays
  const bool disjoint = !before(out, in + n) || !before(in, out + n);
  if (!disjoint)
    throw std::invalid_argument(std::string("bmm::") + function + ": output '" + out_name +
                                "' partially overlaps input '" + in_name +
                                "' (in-place use must pass the very same array)");
}

/// check_overlap of every component of `out` against every component of `in`.
template <class T>
void check_overlap(const char* function, const MutableQuaternionSpan<T>& out,
                   const QuaternionSpan<T>& in, const char* in_name) {
  const std::size_t n = out.size();
  const std::array<const T*, 4> o = {out.w.data(), out.x.data(), out.y.data(), out.z.data()};
  const std::array<const T*, 4> s = {in.w.data(), in.x.data(), in.y.data(), in.z.data()};
  for (const T* po : o)
    for (const T* ps : s) check_overlap(function, "out", po, in_name, ps, n);
}

}  // namespace bmm::simd
