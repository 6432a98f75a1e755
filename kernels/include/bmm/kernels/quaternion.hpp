#pragma once
// Unit quaternions as a value type with an explicit component order.
//
// Order is scalar first, (w, x, y, z), and the product is Hamilton's (i*j = k). Eigen's
// Quaternion stores (x, y, z, w) in coeffs(); the conversions below are the only place the two
// orders meet, so no raw 4-vector ever crosses between them unconverted.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <limits>

namespace bmm {

template <class T>
struct QuaternionT {
  T w{1}, x{0}, y{0}, z{0};

  constexpr QuaternionT() = default;
  constexpr QuaternionT(T w_, T x_, T y_, T z_) : w(w_), x(x_), y(y_), z(z_) {}

  /// From a 4-vector in (w, x, y, z) order — the order of every Bingham basis column.
  static QuaternionT from_wxyz(const Eigen::Matrix<T, 4, 1>& v) { return {v[0], v[1], v[2], v[3]}; }
  /// (w, x, y, z) as a 4-vector.
  Eigen::Matrix<T, 4, 1> wxyz() const { return {w, x, y, z}; }

  static QuaternionT from_eigen(const Eigen::Quaternion<T>& q) { return {q.w(), q.x(), q.y(), q.z()}; }
  Eigen::Quaternion<T> to_eigen() const { return Eigen::Quaternion<T>(w, x, y, z); }
  /// Rotation matrix of a unit quaternion (active rotation, v' = q v q*).
  Eigen::Matrix<T, 3, 3> rotation_matrix() const { return to_eigen().toRotationMatrix(); }

  T dot(const QuaternionT& o) const { return w * o.w + x * o.x + y * o.y + z * o.z; }
  T squared_norm() const { return dot(*this); }
  T norm() const { return std::sqrt(squared_norm()); }
  /// q / |q|. Unchecked (hot path): a zero quaternion gives NaN, a non-finite one a non-finite result.
  QuaternionT normalized() const {
    const T n = norm();
    return {w / n, x / n, y / n, z / n};
  }
  QuaternionT conjugate() const { return {w, -x, -y, -z}; }
  QuaternionT operator-() const { return {-w, -x, -y, -z}; }

  /// Hamilton product: (a o b).w = aw bw - av.bv, (a o b).v = aw bv + bw av + av x bv.
  friend QuaternionT operator*(const QuaternionT& a, const QuaternionT& b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
  }
  friend bool operator==(const QuaternionT&, const QuaternionT&) = default;

  /// Rotates a 3-vector: q (0, v) q*.
  Eigen::Matrix<T, 3, 1> rotate(const Eigen::Matrix<T, 3, 1>& v) const {
    const QuaternionT p = (*this) * QuaternionT{T(0), v.x(), v.y(), v.z()} * conjugate();
    return {p.x, p.y, p.z};
  }
};

/// Inputs (sample files, fits) accept a quaternion as unit when | |q| - 1 | <= this.
inline constexpr double kUnitNormTolerance = 1e-6;

template <class T>
bool is_unit(const QuaternionT<T>& q) {
  return std::abs(q.norm() - T(1)) <= T(kUnitNormTolerance);  // false for NaN
}

/// True for a finite vector (a 3-vector direction or axis, a 4-vector quaternion) with a non-zero
/// component: one that safe_normalized turns into a unit vector, however large (up to DBL_MAX) or
/// small (down to subnormals) its components are.
template <int N>
bool is_direction(const Eigen::Matrix<double, N, 1>& v) {
  return v.allFinite() && v.cwiseAbs().maxCoeff() > 0;
}

/// v / |v| without the overflow or underflow of |v|^2: exactly v.normalized() when |v|^2 is a finite
/// normal number, otherwise v is divided by max |v_i| first. Unchecked: a zero vector stays zero, a
/// non-finite one gives a non-finite result (use is_direction first).
template <int N>
Eigen::Matrix<double, N, 1> safe_normalized(const Eigen::Matrix<double, N, 1>& v) {
  const double n2 = v.squaredNorm();
  if (std::isfinite(n2) && n2 >= std::numeric_limits<double>::min()) return v.normalized();
  const double m = v.cwiseAbs().maxCoeff();
  if (!(m > 0) || !std::isfinite(m)) return v.normalized();
  return (v / m).normalized();
}

using Quaternion = QuaternionT<double>;
using Quaternionf = QuaternionT<float>;

/// Rotation angle between the rotations of two unit quaternions, in degrees, in [0, 180]
/// (unchecked: a NaN input gives NaN):
/// 2 acos(|p . q|) (sign-invariant: q and -q are one rotation). Computed with atan2 of the
/// difference rotation so that it stays accurate for nearly equal rotations, where acos loses
/// half of the digits.
template <class T>
T angular_distance_deg(const QuaternionT<T>& p, const QuaternionT<T>& q) {
  const QuaternionT<T> d = p.conjugate() * q;
  const T s = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
  const T angle = T(2) * std::atan2(s, std::abs(d.w));
  return angle * T(180) / T(3.14159265358979323846);
}

}  // namespace bmm
