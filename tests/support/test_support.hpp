#pragma once
// Shared helpers for the tests: reference data, seeded generators, numeric integration over S^3.
#include "bmm/kernels/quaternion.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <Eigen/QR>

#include <oneapi/tbb/global_control.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace bmm::test {

inline const nlohmann::json& reference() {
  static const nlohmann::json j = [] {
    std::ifstream in(std::string(BMM_TEST_DATA_DIR) + "/bingham-public.json");
    if (!in) throw std::runtime_error("cannot open tests/data/bingham-public.json");
    return nlohmann::json::parse(in);
  }();
  return j;
}

/// A reference orientation by name (stored as rows; column i = v_i).
inline Eigen::Matrix4d reference_orientation(const std::string& name) {
  const auto& rows = reference()["orientations"][name];
  Eigen::Matrix4d V;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) V(r, c) = rows[r][c].get<double>();
  return V;
}

inline double relative_error(double value, double expected) {
  return std::abs(value - expected) / std::abs(expected);
}

/// Haar-random orthonormal 4x4 basis from a seeded generator.
inline Eigen::Matrix4d random_basis(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Eigen::Matrix4d G;
  for (int i = 0; i < 16; ++i) G(i) = n(rng);
  Eigen::HouseholderQR<Eigen::Matrix4d> qr(G);
  Eigen::Matrix4d Q = qr.householderQ();
  return Q;
}

inline Eigen::Vector4d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Eigen::Vector4d v(n(rng), n(rng), n(rng), n(rng));
  return v.normalized();
}

/// A uniformly random rotation: random_unit as a quaternion.
inline bmm::Quaternion random_rotation(std::mt19937_64& rng) { return bmm::Quaternion::from_wxyz(random_unit(rng)); }

/// An orthonormal Bingham basis whose last column (the mode) is the unit quaternion q, the others
/// q o (i, j, k): column i is q o e_i, i.e. the columns of q's left-multiplication matrix L(q),
/// reordered (L(q) is orthogonal and L(q) (1, 0, 0, 0) = q).
inline Eigen::Matrix4d basis_with_mode(const bmm::Quaternion& q) {
  const bmm::Quaternion e[4] = {{0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}, {1, 0, 0, 0}};
  Eigen::Matrix4d V;
  for (int i = 0; i < 4; ++i) V.col(i) = (q * e[i]).wxyz();
  return V;
}

/// The same for a mode given as a 4-vector (w, x, y, z), normalized here.
inline Eigen::Matrix4d basis_with_mode(const Eigen::Vector4d& mode) {
  return basis_with_mode(bmm::Quaternion::from_wxyz(mode.normalized()));
}

/// The rotation by `angle` radians about the axis (x, y, z) (any nonzero length), as a unit quaternion.
inline bmm::Quaternion axis_angle(double angle, double x, double y, double z) {
  const double n = std::sqrt(x * x + y * y + z * z);
  return {std::cos(angle / 2), std::sin(angle / 2) * x / n, std::sin(angle / 2) * y / n, std::sin(angle / 2) * z / n};
}

/// The threads a oneTBB arena may use in this process (oneTBB's max_allowed_parallelism, by default
/// the cores it may run on): a filter asked for more threads uses this many.
inline int allowed_threads() {
  return static_cast<int>(
      oneapi::tbb::global_control::active_value(oneapi::tbb::global_control::max_allowed_parallelism));
}

/// True when BMM_TEST_QUICK is set (the sanitizer test presets set it): long statistical tests then run
/// fewer repetitions, with every per-run check unchanged; what the sanitizers look for (memory and
/// undefined behaviour) is the same in each repetition.
inline bool quick_test_mode() { return std::getenv("BMM_TEST_QUICK") != nullptr; }

/// Gauss-Legendre nodes and weights on [0, 1] (Newton on the Legendre recurrence).
inline void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.resize(n);
  w.resize(n);
  for (int i = 0; i < n; ++i) {
    double t = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));
    double dp = 0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = t;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * t * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (t * p1 - p0) / (t * t - 1);
      const double dt = p1 / dp;
      t -= dt;
      if (std::abs(dt) < 1e-16) break;
    }
    x[i] = 0.5 * (1 - t);
    w[i] = 1.0 / ((1 - t * t) * dp * dp);
  }
}

/// Int_{S^3} f(x) dS by the product rule in Hopf coordinates
/// x = (cos t cos a, cos t sin a, sin t cos b, sin t sin b), dS = cos t sin t dt da db,
/// Gauss-Legendre in t on [0, pi/2] and the (spectrally accurate) trapezoid rule in the angles.
/// Independent of everything in the library; accurate to ~1e-14 for smooth f of moderate size.
template <class F>
double integrate_sphere(F&& f, int nt = 96, int na = 96) {
  std::vector<double> gx, gw;
  gauss_legendre(nt, gx, gw);
  const double ht = std::numbers::pi / 2, ha = 2 * std::numbers::pi / na;
  double sum = 0;
  for (int i = 0; i < nt; ++i) {
    const double t = gx[i] * ht, ct = std::cos(t), st = std::sin(t);
    double inner = 0;
    for (int j = 0; j < na; ++j) {
      const double a = (j + 0.5) * ha;
      for (int k = 0; k < na; ++k) {
        const double b = (k + 0.5) * ha;
        inner += f(Eigen::Vector4d(ct * std::cos(a), ct * std::sin(a), st * std::cos(b), st * std::sin(b)));
      }
    }
    sum += gw[i] * ht * ct * st * inner * ha * ha;
  }
  return sum;
}

}  // namespace bmm::test
