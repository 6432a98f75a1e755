#pragma once
// What the rotation and the view generators (rotation_sequences.cpp, view_sequences.cpp) share: the
// seed's stream numbers, the uniform rotation, rotations about an axis and the axis check.
#include "bmm/experiments/synthetic.hpp"

#include "format_number.hpp"
#include "random_stream.hpp"

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>

namespace bmm::synthetic {

using detail::format_number;

constexpr double kPi = std::numbers::pi;
constexpr double kDegree = kPi / 180;

// Stream numbers of the seed (documented in the header).
constexpr std::uint64_t kTruthStream = 0, kNoiseStream = 1, kFlipStream = 2, kOutlierStream = 3, kMotionStream = 4,
                        kProcessNoiseStream = 5, kViewStreamBase = 1000;

// Uniform on SO(3): a standard normal 4-vector, normalized (isotropic on S^3), sign fixed to w >= 0.
inline Quaternion uniform_rotation(RandomStream& rng) {
  Eigen::Vector4d v;
  do {
    for (int i = 0; i < 4; ++i) v[i] = rng.normal();
  } while (!(v.norm() > 1e-6));  // a zero vector has probability ~0; redrawn all the same
  v.normalize();
  if (v[0] < 0) v = -v;
  return Quaternion::from_wxyz(v);
}

inline Quaternion rotation_about(const Eigen::Vector3d& unit_axis, double angle) {
  const double s = std::sin(angle / 2);
  return Quaternion{std::cos(angle / 2), s * unit_axis.x(), s * unit_axis.y(), s * unit_axis.z()};
}

inline Quaternion positive_w(const Quaternion& q) { return q.w < 0 ? -q : q; }

inline std::string check_axis(const Eigen::Vector3d& axis, const char* name) {
  if (!is_direction(axis))
    return std::string(name) + " = (" + format_number(axis.x()) + ", " + format_number(axis.y()) + ", " +
           format_number(axis.z()) + ") must be a finite non-zero vector";
  return {};
}

}  // namespace bmm::synthetic
