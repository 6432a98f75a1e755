// SIMD bodies of the batch quaternion kernels (formulas in bmm/kernels/quaternion_batch.hpp),
// compiled per SIMD target (kernels/internal/simd_dispatch.hpp; the forwarding in quaternion_batch.cpp).
// Explicitly vectorized with xsimd: one register holds W consecutive w's (x's, ...) of the SoA
// arrays, so every kernel is the scalar formula written once on registers.

#include "bmm/kernels/quaternion_batch.hpp"

#include "quaternion_batch_instances.hpp"

#include "simd_block.hpp"
#include "simd_rows.hpp"

#include <cmath>
#include <numbers>

namespace bmm::BMM_SIMD_NS {
namespace {

using simd::Batch;

template <class T>
using Q4 = std::array<Batch<T>, 4>;

// Identity quaternion for the unused lanes of the tail block.
template <class T>
constexpr std::array<T, 4> kIdentityPad = {T(1), T(0), T(0), T(0)};

/// Hamilton product on registers, as fused multiply-adds.
template <class T>
inline void hamilton(const Batch<T>& aw, const Batch<T>& ax, const Batch<T>& ay, const Batch<T>& az,
                     const Batch<T>& bw, const Batch<T>& bx, const Batch<T>& by, const Batch<T>& bz,
                     Q4<T>& o) {
  // w = aw bw - ax bx - ay by - az bz
  o[0] = xsimd::fnma(az, bz, xsimd::fnma(ay, by, xsimd::fnma(ax, bx, aw * bw)));
  // x = aw bx + ax bw + ay bz - az by
  o[1] = xsimd::fnma(az, by, xsimd::fma(ay, bz, xsimd::fma(ax, bw, aw * bx)));
  // y = aw by - ax bz + ay bw + az bx
  o[2] = xsimd::fma(az, bx, xsimd::fma(ay, bw, xsimd::fnma(ax, bz, aw * by)));
  // z = aw bz + ax by - ay bx + az bw
  o[3] = xsimd::fma(az, bw, xsimd::fnma(ay, bx, xsimd::fma(ax, by, aw * bz)));
}

template <class T>
std::array<const T*, 4> pointers(const QuaternionSpan<T>& q) {
  return {q.w.data(), q.x.data(), q.y.data(), q.z.data()};
}
template <class T>
std::array<T*, 4> pointers(const MutableQuaternionSpan<T>& q) {
  return {q.w.data(), q.x.data(), q.y.data(), q.z.data()};
}

/// Checks that the views `a` and `out` are consistent and equally long; returns n.
template <class T>
std::size_t checked_pair(const char* function, const QuaternionSpan<T>& in, const char* in_name,
                         const MutableQuaternionSpan<T>& out) {
  const std::size_t n = simd::checked_size<T>(function, in_name, in);
  simd::check_size(function, "out", simd::checked_size<T>(function, "out", out), in_name, n);
  simd::check_overlap(function, out, in, in_name);
  return n;
}

/// Vector part cross-product helpers for rotate: t = 2 (u x v), v' = v + w t + u x t.
template <class T>
inline void rotate_registers(const Batch<T>& w, const Batch<T>& ux, const Batch<T>& uy,
                             const Batch<T>& uz, const Batch<T>& vx, const Batch<T>& vy,
                             const Batch<T>& vz, Batch<T>& ox, Batch<T>& oy, Batch<T>& oz) {
  const Batch<T> two(T(2));
  const Batch<T> tx = two * xsimd::fms(uy, vz, uz * vy);
  const Batch<T> ty = two * xsimd::fms(uz, vx, ux * vz);
  const Batch<T> tz = two * xsimd::fms(ux, vy, uy * vx);
  ox = vx + xsimd::fma(w, tx, xsimd::fms(uy, tz, uz * ty));
  oy = vy + xsimd::fma(w, ty, xsimd::fms(uz, tx, ux * tz));
  oz = vz + xsimd::fma(w, tz, xsimd::fms(ux, ty, uy * tx));
}

template <class T>
void check_vector_outputs(const char* function, std::size_t n, std::span<T> ox, std::span<T> oy,
                          std::span<T> oz) {
  simd::check_size(function, "out_x", ox.size(), "q", n);
  simd::check_size(function, "out_y", oy.size(), "q", n);
  simd::check_size(function, "out_z", oz.size(), "q", n);
}

/// 2 atan2(|vec d|, |w d|) in degrees, d = a* o b, on registers.
template <class T>
inline Batch<T> angle_deg_registers(const Q4<T>& d) {
  const Batch<T> s = xsimd::sqrt(xsimd::fma(d[1], d[1], xsimd::fma(d[2], d[2], d[3] * d[3])));
  return Batch<T>(T(360) / std::numbers::pi_v<T>) * xsimd::atan2(s, xsimd::abs(d[0]));
}

}  // namespace

// The kernels reading two quaternion spans a, b into out: their checks (sizes, overlaps; the count
// returned), their eight input pointers and the padding of a tail (two identities).
template <class T>
std::size_t checked_two_inputs(const char* f, QuaternionInput<T> a, QuaternionInput<T> b,
                               MutableQuaternionSpan<T> out) {
  const std::size_t n = checked_pair<T>(f, a, "a", out);
  simd::check_size(f, "b", simd::checked_size<T>(f, "b", b), "a", n);
  simd::check_overlap(f, out, b, "b");
  return n;
}
template <class T>
std::array<const T*, 8> pointers(QuaternionInput<T> a, QuaternionInput<T> b) {
  const auto pa = pointers(a), pb = pointers(b);
  return {pa[0], pa[1], pa[2], pa[3], pb[0], pb[1], pb[2], pb[3]};
}
template <class T>
constexpr std::array<T, 8> kTwoIdentitiesPad = {1, 0, 0, 0, 1, 0, 0, 0};

template <class T>
void multiply(QuaternionInput<T> a, QuaternionInput<T> b, MutableQuaternionSpan<T> out) {
  const std::size_t n = checked_two_inputs<T>("multiply", a, b, out);
  simd::for_each_block<T, 8, 4>(n, pointers<T>(a, b), kTwoIdentitiesPad<T>, pointers(out),
                                [](const std::array<Batch<T>, 8>& x, Q4<T>& o) {
                                  hamilton<T>(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], o);
                                });
}

template <class T>
void multiply(const QuaternionT<T>& a, QuaternionInput<T> b, MutableQuaternionSpan<T> out) {
  const std::size_t n = checked_pair<T>("multiply", b, "b", out);
  const Batch<T> aw(a.w), ax(a.x), ay(a.y), az(a.z);
  simd::for_each_block<T, 4, 4>(
      n, pointers(b), kIdentityPad<T>, pointers(out),
      [&](const Q4<T>& x, Q4<T>& o) { hamilton<T>(aw, ax, ay, az, x[0], x[1], x[2], x[3], o); });
}

template <class T>
void multiply(QuaternionInput<T> a, const QuaternionT<T>& b, MutableQuaternionSpan<T> out) {
  const std::size_t n = checked_pair<T>("multiply", a, "a", out);
  const Batch<T> bw(b.w), bx(b.x), by(b.y), bz(b.z);
  simd::for_each_block<T, 4, 4>(
      n, pointers(a), kIdentityPad<T>, pointers(out),
      [&](const Q4<T>& x, Q4<T>& o) { hamilton<T>(x[0], x[1], x[2], x[3], bw, bx, by, bz, o); });
}

template <class T>
void compose_normalized(QuaternionInput<T> a, const QuaternionT<T>& t, QuaternionInput<T> b, MutableQuaternionSpan<T> out) {
  const std::size_t n = checked_two_inputs<T>("compose_normalized", a, b, out);
  const Batch<T> tw(t.w), tx(t.x), ty(t.y), tz(t.z), one(T(1));
  simd::for_each_block<T, 8, 4>(n, pointers<T>(a, b), kTwoIdentitiesPad<T>, pointers(out), [&](const std::array<Batch<T>, 8>& x, Q4<T>& o) {
    Q4<T> at;
    hamilton<T>(x[0], x[1], x[2], x[3], tw, tx, ty, tz, at);
    Q4<T> p;
    hamilton<T>(at[0], at[1], at[2], at[3], x[4], x[5], x[6], x[7], p);
    const Batch<T> inv =
        one / xsimd::sqrt(xsimd::fma(p[0], p[0], xsimd::fma(p[1], p[1], xsimd::fma(p[2], p[2], p[3] * p[3]))));
    for (std::size_t k = 0; k < 4; ++k) o[k] = p[k] * inv;
  });
}

// Plain loops, written so that the compiler vectorizes them for the kernels' target: the strided
// copy, then the norm test over the component arrays (a count, no branch).
template <class T>
bool from_rows(const T* rows, MutableQuaternionSpan<T> out) {
  const std::size_t n = simd::checked_size<T>("from_rows", "out", out);
  auto inside = Batch<T>(T(0)) == Batch<T>(T(0));
  simd::for_each_row_block<T, 4>(n, rows, pointers(out), [&](const Q4<T>& q, Q4<T>& o) {
    inside = inside && simd::unit_band<T>(q);
    o = q;
  });
  return xsimd::all(inside);
}

template <class T>
void to_rows(QuaternionInput<T> q, T* rows) {
  const std::size_t n = simd::checked_size<T>("to_rows", "q", q);
  constexpr std::size_t W = Batch<T>::size;
  const std::array<const T*, 4> in = pointers(q);
  std::size_t i = 0;
  for (; i + W <= n; i += W)
    simd::store_rows<T>({Batch<T>::load_unaligned(in[0] + i), Batch<T>::load_unaligned(in[1] + i),
                         Batch<T>::load_unaligned(in[2] + i), Batch<T>::load_unaligned(in[3] + i)},
                        rows + 4 * i);
  for (; i < n; ++i)
    for (std::size_t k = 0; k < 4; ++k) rows[4 * i + k] = in[k][i];
}

template <class T>
void conjugate(QuaternionInput<T> in, MutableQuaternionSpan<T> out) {
  const std::size_t n = checked_pair<T>("conjugate", in, "in", out);
  simd::for_each_block<T, 4, 4>(n, pointers(in), kIdentityPad<T>, pointers(out),
                                [](const Q4<T>& x, Q4<T>& o) {
                                  o[0] = x[0];
                                  o[1] = -x[1];
                                  o[2] = -x[2];
                                  o[3] = -x[3];
                                });
}

template <class T>
void normalize(QuaternionInput<T> in, MutableQuaternionSpan<T> out) {
  const std::size_t n = checked_pair<T>("normalize", in, "in", out);
  simd::for_each_block<T, 4, 4>(
      n, pointers(in), kIdentityPad<T>, pointers(out), [](const Q4<T>& x, Q4<T>& o) {
        // sqrt + divide rather than an approximate reciprocal sqrt: full precision, and xsimd
        // 8.1's AVX-512 rsqrt does not compile.
        const Batch<T> norm = xsimd::sqrt(
            xsimd::fma(x[0], x[0], xsimd::fma(x[1], x[1], xsimd::fma(x[2], x[2], x[3] * x[3]))));
        for (std::size_t k = 0; k < 4; ++k) o[k] = x[k] / norm;
      });
}

template <class T>
void rotate(QuaternionInput<T> q, ComponentInput<T> vx, ComponentInput<T> vy, ComponentInput<T> vz,
            std::span<T> out_x, ComponentOutput<T> out_y, ComponentOutput<T> out_z) {
  constexpr const char* f = "rotate";
  const std::size_t n = simd::checked_size<T>(f, "q", q);
  simd::check_size(f, "vectors_x", vx.size(), "q", n);
  simd::check_size(f, "vectors_y", vy.size(), "q", n);
  simd::check_size(f, "vectors_z", vz.size(), "q", n);
  check_vector_outputs(f, n, out_x, out_y, out_z);
  const std::array<const T*, 7> in = {q.w.data(), q.x.data(), q.y.data(), q.z.data(),
                                      vx.data(),  vy.data(),  vz.data()};
  const std::array<const char*, 7> in_names = {"q.w",       "q.x",       "q.y",      "q.z",
                                               "vectors_x", "vectors_y", "vectors_z"};
  const std::array<T*, 3> out = {out_x.data(), out_y.data(), out_z.data()};
  const std::array<const char*, 3> out_names = {"out_x", "out_y", "out_z"};
  for (std::size_t o = 0; o < 3; ++o)
    for (std::size_t k = 0; k < 7; ++k)
      simd::check_overlap(f, out_names[o], out[o], in_names[k], in[k], n);
  const std::array<T, 7> pad = {1, 0, 0, 0, 0, 0, 0};
  simd::for_each_block<T, 7, 3>(
      n, in, pad, out, [](const std::array<Batch<T>, 7>& x, std::array<Batch<T>, 3>& o) {
        rotate_registers<T>(x[0], x[1], x[2], x[3], x[4], x[5], x[6], o[0], o[1], o[2]);
      });
}

template <class T>
void rotate(QuaternionInput<T> q, const Eigen::Matrix<T, 3, 1>& v, ComponentOutput<T> out_x,
            ComponentOutput<T> out_y, ComponentOutput<T> out_z) {
  constexpr const char* f = "rotate";
  const std::size_t n = simd::checked_size<T>(f, "q", q);
  check_vector_outputs(f, n, out_x, out_y, out_z);
  const auto in = pointers(q);
  const std::array<const char*, 4> in_names = {"q.w", "q.x", "q.y", "q.z"};
  const std::array<T*, 3> out = {out_x.data(), out_y.data(), out_z.data()};
  const std::array<const char*, 3> out_names = {"out_x", "out_y", "out_z"};
  for (std::size_t o = 0; o < 3; ++o)
    for (std::size_t k = 0; k < 4; ++k)
      simd::check_overlap(f, out_names[o], out[o], in_names[k], in[k], n);
  const Batch<T> vx(v.x()), vy(v.y()), vz(v.z());
  simd::for_each_block<T, 4, 3>(
      n, in, kIdentityPad<T>, out, [&](const Q4<T>& x, std::array<Batch<T>, 3>& o) {
        rotate_registers<T>(x[0], x[1], x[2], x[3], vx, vy, vz, o[0], o[1], o[2]);
      });
}

template <class T>
void angular_distance_deg(QuaternionInput<T> a, QuaternionInput<T> b, std::span<T> out) {
  constexpr const char* f = "angular_distance_deg";
  const std::size_t n = simd::checked_size<T>(f, "a", a);
  simd::check_size(f, "b", simd::checked_size<T>(f, "b", b), "a", n);
  simd::check_size(f, "out", out.size(), "a", n);
  const auto pa = pointers(a), pb = pointers(b);
  const std::array<const T*, 8> in = {pa[0], pa[1], pa[2], pa[3], pb[0], pb[1], pb[2], pb[3]};
  const std::array<const char*, 8> in_names = {"a.w", "a.x", "a.y", "a.z",
                                               "b.w", "b.x", "b.y", "b.z"};
  for (std::size_t k = 0; k < 8; ++k)
    simd::check_overlap(f, "out", out.data(), in_names[k], in[k], n);
  const std::array<T, 8> pad = {1, 0, 0, 0, 1, 0, 0, 0};
  simd::for_each_block<T, 8, 1>(n, in, pad, {out.data()},
                                [](const std::array<Batch<T>, 8>& x, std::array<Batch<T>, 1>& o) {
                                  Q4<T> d;
                                  // a* o b: conjugating a only flips the signs of its vector part.
                                  hamilton<T>(x[0], -x[1], -x[2], -x[3], x[4], x[5], x[6], x[7], d);
                                  o[0] = angle_deg_registers<T>(d);
                                });
}

template <class T>
void angular_distance_deg(const QuaternionT<T>& ref, QuaternionInput<T> b,
                          std::type_identity_t<std::span<T>> out) {
  constexpr const char* f = "angular_distance_deg";
  const std::size_t n = simd::checked_size<T>(f, "b", b);
  simd::check_size(f, "out", out.size(), "b", n);
  const auto pb = pointers(b);
  const std::array<const char*, 4> in_names = {"b.w", "b.x", "b.y", "b.z"};
  for (std::size_t k = 0; k < 4; ++k)
    simd::check_overlap(f, "out", out.data(), in_names[k], pb[k], n);
  const Batch<T> rw(ref.w), rx(-ref.x), ry(-ref.y), rz(-ref.z);  // ref*
  simd::for_each_block<T, 4, 1>(n, pb, kIdentityPad<T>, {out.data()},
                                [&](const Q4<T>& x, std::array<Batch<T>, 1>& o) {
                                  Q4<T> d;
                                  hamilton<T>(rw, rx, ry, rz, x[0], x[1], x[2], x[3], d);
                                  o[0] = angle_deg_registers<T>(d);
                                });
}

BMM_INSTANTIATE_QUATERNION_BATCH(float)
BMM_INSTANTIATE_QUATERNION_BATCH(double)

}  // namespace bmm::BMM_SIMD_NS
