#pragma once
// Batch quaternion kernels over structure-of-arrays views (soa.hpp), explicitly vectorized.
//
// Every kernel is a free function over spans; T is float or double (explicitly instantiated in
// quaternion_batch_simd.cpp, where the SIMD code lives, compiled once per SIMD target: simd_target.hpp;
// no SIMD type appears here). T is deduced from the output view (or from the fixed quaternion), so
// the inputs accept anything convertible to
// QuaternionSpan<T>: a QuaternionArray<T>, a MutableQuaternionSpan<T>, a QuaternionSpan<T>.
//
// Contract shared by all kernels:
// - Sizes: every view (and each of its four component spans) must have the same length n;
//   otherwise std::invalid_argument naming the sizes. Checked once per call, never per element.
// - Aliasing: an output array may be the very same array as an input array (same data, same
//   size: in-place), but must not partially overlap one (std::invalid_argument).
// - Alignment: none required. Spans may start at any element offset; the kernels use unaligned
//   loads and stores, which x86-64 runs as fast as aligned ones when the data are aligned.
// - Any n, including 0 and n not a multiple of the register width (the tail is evaluated by the
//   same SIMD code on a padded copy, so it is as accurate as the body).
// - Inputs are not validated for finiteness or unit norm (hot path); where a formula assumes a
//   unit quaternion it says so.
// - Accuracy (tests/test_quaternion_batch.cpp, against long double; eps_T = machine epsilon of T;
//   tested bound, then measured maximum over AVX-512 and SSE2 builds): multiply, per component of
//   unit inputs, 4 eps_T (1.0); normalize 2 eps_T (0.96); rotate 8 eps_T |v| (3.0); conjugate
//   exact.
#include "bmm/kernels/quaternion.hpp"
#include "bmm/kernels/soa.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace bmm {

/// Input views are taken in a non-deduced context so that implicit conversions apply.
template <class T>
using QuaternionInput = std::type_identity_t<QuaternionSpan<T>>;
template <class T>
using ComponentInput = std::type_identity_t<std::span<const T>>;
template <class T>
using ComponentOutput = std::type_identity_t<std::span<T>>;

// ---------------------------------------------------------------------------------------------
// Hamilton product (quaternion.hpp):
//   (a o b).w = aw bw - av . bv,   (a o b).v = aw bv + bw av + av x bv.
// ---------------------------------------------------------------------------------------------

/// out[i] = a[i] o b[i]. out may be a or b (in place).
template <class T>
void multiply(QuaternionInput<T> a, QuaternionInput<T> b, MutableQuaternionSpan<T> out);

/// out[i] = a o b[i], one fixed quaternion on the left (noise on the left: z = w o q, paper eq. 8).
template <class T>
void multiply(const QuaternionT<T>& a, QuaternionInput<T> b, MutableQuaternionSpan<T> out);

/// out[i] = a[i] o b, one fixed quaternion on the right (e.g. an object symmetry s: q o s).
template <class T>
void multiply(QuaternionInput<T> a, const QuaternionT<T>& b, MutableQuaternionSpan<T> out);

/// out[i] = p / |p| with p = (a[i] o t) o b[i]: a sample, a fixed rotation and a state composed and
/// renormalized in one pass (the SMC prediction n o u o x). The products as multiply's; the
/// normalization multiplies by one reciprocal (1 / |p|): within 4 eps_T of unit norm, each component
/// within 3 eps_T of p / |p|. out may be a or b (in place).
template <class T>
void compose_normalized(QuaternionInput<T> a, const QuaternionT<T>& t, QuaternionInput<T> b, MutableQuaternionSpan<T> out);

/// out[i] = in[i]* = (w, -x, -y, -z). Exact.
template <class T>
void conjugate(QuaternionInput<T> in, MutableQuaternionSpan<T> out);

/// out[i] = in[i] / |in[i]|, |q| = sqrt(w^2 + x^2 + y^2 + z^2) (a correctly rounded sqrt and a
/// division, no approximate reciprocal square root). A zero quaternion gives NaN.
template <class T>
void normalize(QuaternionInput<T> in, MutableQuaternionSpan<T> out);

// ---------------------------------------------------------------------------------------------
// Rotation of 3-vectors, v' = q (0, v) q* for unit q, evaluated as
//   t = 2 (u x v),  v' = v + w t + u x t      (u = (x, y, z) of q),
// which is q v q* exactly when |q| = 1 (21 operations instead of two Hamilton products' 56).
// ---------------------------------------------------------------------------------------------

/// out[i] = q[i] v[i] q[i]*, vectors as three component spans. The outputs may be the inputs.
/// (T is deduced from out_x; everything else converts.)
template <class T>
void rotate(QuaternionInput<T> q, ComponentInput<T> vx, ComponentInput<T> vy, ComponentInput<T> vz,
            std::span<T> out_x, ComponentOutput<T> out_y, ComponentOutput<T> out_z);

/// out[i] = q[i] v q[i]*: one fixed vector seen under many rotations (e.g. an object axis for the
/// extended Gaussian image pictures).
template <class T>
void rotate(QuaternionInput<T> q, const Eigen::Matrix<T, 3, 1>& v, ComponentOutput<T> out_x,
            ComponentOutput<T> out_y, ComponentOutput<T> out_z);

// ---------------------------------------------------------------------------------------------
// Rotation angle between two rotations, in degrees, in [0, 180], sign-invariant (q ~ -q):
//   d = a* o b,   angle = 2 atan2(|vec(d)|, |w(d)|) * 180 / pi.
// Equal to 2 acos(|a . b|) for unit quaternions, but accurate for nearly equal rotations, where
// acos loses half of the digits. The ratio in atan2 makes it scale-invariant: a and b need not be
// exactly unit. Error <= 4 eps_T (1 + angle) radians (tested; measured max 1.22 eps_T (1 + angle)
// in float, 1.08 in double): ~1e-7 rad absolute in float, ~2e-16 rad in double, even at 1e-7 rad.
// ---------------------------------------------------------------------------------------------

/// out[i] = angle between a[i] and b[i], degrees.
template <class T>
void angular_distance_deg(QuaternionInput<T> a, QuaternionInput<T> b, std::span<T> out);

/// out[i] = angle between ref and b[i], degrees (e.g. error of every particle w.r.t. ground truth).
template <class T>
void angular_distance_deg(const QuaternionT<T>& ref, QuaternionInput<T> b,
                          std::type_identity_t<std::span<T>> out);

// ---------------------------------------------------------------------------------------------
// Row-major records (w, x, y, z, w, x, ...: a numpy (N, 4) array, a file's rows) to and from the
// structure of arrays, vectorized for the kernels' target.
// ---------------------------------------------------------------------------------------------

/// The band of |q|^2 that from_rows accepts: strictly inside [(1 - tol)^2, (1 + tol)^2],
/// tol = kUnitNormTolerance, by a relative 1e-12 (so a row it accepts passes the exact |q| check).
inline constexpr double kUnitBandLow = (1 - kUnitNormTolerance) * (1 - kUnitNormTolerance) * (1 + 1e-12);
inline constexpr double kUnitBandHigh = (1 + kUnitNormTolerance) * (1 + kUnitNormTolerance) * (1 - 1e-12);

/// out[i] = (rows[4i], rows[4i + 1], rows[4i + 2], rows[4i + 3]) for i < out.size(), exact (the
/// records deinterleaved in registers); returns whether every |out[i]|^2 lies in
/// [kUnitBandLow, kUnitBandHigh]: false for any row outside it, NaN and infinity included (the copy
/// is complete either way; the caller then checks the rows one by one for its message). In double
/// the verdict is exact up to the band's 1e-12 margin; in float |q|^2 is summed in float against
/// the band narrowed by 1e-6 at each end, so a float row within 1e-6 of its edges may be refused
/// (and the caller's row-by-row check decides). `rows` must not overlap `out`.
template <class T>
bool from_rows(const T* rows, MutableQuaternionSpan<T> out);

/// rows[4i..4i + 3] = (q[i].w, q[i].x, q[i].y, q[i].z), exact. `rows` must not overlap `q`.
template <class T>
void to_rows(QuaternionInput<T> q, T* rows);

// ---------------------------------------------------------------------------------------------
// Conversions to and from Eigen. Eigen::Quaternion stores coeffs() as (x, y, z, w); the SoA views
// and the 4 x n matrix are (w, x, y, z) (matrix rows w, x, y, z, one quaternion per column).
//
// Defined inline: they are plain copies with nothing to vectorize, and so no Eigen container is
// allocated on one side of the library boundary (built with -march=native) and freed on the
// other (its users, built without) — the root CMakeLists caps Eigen's alignment for that reason.
// ---------------------------------------------------------------------------------------------

/// SoA view -> vector of Eigen quaternions (resized to q.size()).
template <class T>
void to_eigen(QuaternionInput<T> q, std::vector<Eigen::Quaternion<T>>& out) {
  out.resize(q.size());
  for (std::size_t i = 0; i < q.size(); ++i)
    out[i] = Eigen::Quaternion<T>(q.w[i], q.x[i], q.y[i], q.z[i]);
}

/// SoA view -> 4 x n matrix, rows (w, x, y, z) (resized to 4 x q.size()).
template <class T>
void to_eigen(QuaternionInput<T> q, Eigen::Matrix<T, 4, Eigen::Dynamic>& out) {
  out.resize(4, static_cast<Eigen::Index>(q.size()));
  for (std::size_t i = 0; i < q.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    out(0, c) = q.w[i];
    out(1, c) = q.x[i];
    out(2, c) = q.y[i];
    out(3, c) = q.z[i];
  }
}

/// Vector of Eigen quaternions -> owning SoA array.
template <class T>
QuaternionArray<T> from_eigen(const std::vector<Eigen::Quaternion<T>>& q) {
  QuaternionArray<T> out(q.size());
  for (std::size_t i = 0; i < q.size(); ++i) out.set(i, {q[i].w(), q[i].x(), q[i].y(), q[i].z()});
  return out;
}

/// Any 4 x n Eigen expression, rows (w, x, y, z), one quaternion per column -> owning SoA array.
/// Throws std::invalid_argument if it does not have 4 rows.
template <class Derived>
QuaternionArray<typename Derived::Scalar> from_eigen(const Eigen::MatrixBase<Derived>& m) {
  if (m.rows() != 4)
    throw std::invalid_argument("bmm::from_eigen: matrix has " + std::to_string(m.rows()) +
                                " rows, expected 4 (w, x, y, z), one quaternion per column");
  QuaternionArray<typename Derived::Scalar> out(static_cast<std::size_t>(m.cols()));
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    out.set(static_cast<std::size_t>(c), {m(0, c), m(1, c), m(2, c), m(3, c)});
  return out;
}

}  // namespace bmm
