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
#include <vector>

namespace bmm::synthetic {

using detail::format_number;

constexpr double kPi = std::numbers::pi;
constexpr double kDegree = kPi / 180;

// Stream numbers of the seed (documented in the header).
constexpr std::uint64_t kTruthStream = 0, kNoiseStream = 1, kFlipStream = 2, kOutlierStream = 3, kMotionStream = 4,
                        kProcessNoiseStream = 5, kViewStreamBase = 1000, kViewMotionStreamBase = 1ULL << 30,
                        kViewProcessNoiseStreamBase = 3ULL << 29;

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

// A moving object's path (synthetic.hpp, "Moving objects"): x_0 = start, x_t = n_t o u_t o x_{t-1}
// for t < n into `truths` (w >= 0) and u_t into `motions` (u_0 = identity). The spin axis, then per
// view the tumble axis and theta_t, come from `path_rng`; the seed of the one bmm::sample call that
// draws n_1..n_{n-1} from `noise_seed_rng` (not drawn without process noise).
void motion_path(const MotionOptions& motion, const Quaternion& start, std::size_t n, RandomStream& path_rng,
                 RandomStream& noise_seed_rng, std::vector<Quaternion>& truths, std::vector<Quaternion>& motions);

inline std::string check_axis(const Eigen::Vector3d& axis, const char* name) {
  if (!is_direction(axis))
    return std::string(name) + " = (" + format_number(axis.x()) + ", " + format_number(axis.y()) + ", " +
           format_number(axis.z()) + ") must be a finite non-zero vector";
  return {};
}

}  // namespace bmm::synthetic
