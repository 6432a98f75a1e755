#pragma once
// The view-classification scenes of the benchmarks (the card's 28-component stress case): the
// training directions and a generated measurement sequence.
#include "bmm/models/measurement_models.hpp"

#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

namespace bmm_bench {

/// n training directions over the upper half-sphere (a Fibonacci lattice), as the paper's views.
inline std::vector<Eigen::Vector3d> half_sphere_directions(int n) {
  std::vector<Eigen::Vector3d> d;
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (i + 0.5) / n;  // (0, 1]
    const double r = std::sqrt(1 - z * z);
    d.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return d;
}

/// One object (orientation `truth`) seen from a camera that visits the 28 training views in a fixed
/// pseudo-random order (starting at `offset`); the classifier puts 0.8 on the true view and shares 0.2
/// over the rest. All measurement mixtures are built up front (a robot's perception stage makes them).
inline std::vector<bmm::BinghamMixture> view_sequence(std::size_t steps,
                                                      const bmm::Quaternion& truth = bmm::Quaternion(0.9, 0.1, -0.3, 0.2).normalized(),
                                                      std::size_t offset = 0) {
  const std::vector<Eigen::Vector3d> directions = half_sphere_directions(28);
  bmm::ViewModelOptions vo;
  vo.directions = directions;
  const bmm::ViewClassificationModel model(vo);
  std::vector<bmm::BinghamMixture> z;
  z.reserve(steps);
  for (std::size_t t = 0; t < steps; ++t) {
    const std::size_t view = (11 * (t + offset) + 3) % directions.size();
    const Eigen::Vector3d c = truth.normalized().rotate(directions[view]);
    const bmm::Quaternion camera = bmm::shortest_arc(Eigen::Vector3d(0, 0, 1), -c);  // -R_cam e_z = c
    std::vector<double> p(directions.size(), 0.2 / (directions.size() - 1));
    p[view] = 0.8;
    z.push_back(model.measurement_mixture(camera, p));
  }
  return z;
}

}  // namespace bmm_bench
