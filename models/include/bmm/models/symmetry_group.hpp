#pragma once
// Finite rotation groups of a symmetric object, in the object frame, as unit quaternions (w, x, y, z):
// the cyclic C_n, the dihedral D_n and the rotation groups of the regular polyhedra, T (tetrahedron),
// O (cube, octahedron) and I (icosahedron, dodecahedron); and the check that a set of rotations is a
// group. Each rotation appears once, as one of its two quaternions q and -q, identity first.
//
// The frame of a group: a main axis a and a second axis b perpendicular to it (object frame).
// - C_n: rotations by 2 pi k / n about a (b unused).
// - D_n: C_n about a, then the n half turns about the axes in the plane perpendicular to a at angles
//   pi k / n from b (k = 0..n-1): order 2n. D_1 is {identity, the half turn about b}.
// - T, O, I: the group in the standard frame in which the half turns about x, y, z are elements, then
//   carried to the object frame by the rotation taking x to b and z to a. So for T and I a and b are
//   two-fold axes, for O (the cube with face normals along a, b, a x b) four-fold axes; T's three-fold
//   axes are the cube's diagonals (+-1, +-1, +-1), I's five-fold axes (0, +-1, +-phi) and their cyclic
//   permutations (phi the golden ratio). Orders 12, 24, 60.
#include "bmm/kernels/quaternion.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace bmm {

/// Two rotations are one group element when they are this close, in degrees: so typed six-decimal
/// quaternions compose to elements of the group; distinct elements of any practical group are far
/// further apart (I's closest are 72 degrees).
inline constexpr double kSymmetryToleranceDeg = 1e-3;

/// The second axis must be perpendicular to the main one within this (|a . b| / (|a| |b|)); it is then
/// made exactly perpendicular (its component along a removed).
inline constexpr double kAxisPerpendicularTolerance = 1e-6;

/// The cyclic group C_n about a unit object axis a (any non-zero vector, normalized): rotations by
/// 2 pi k / n, ordered by angle magnitude with the positive angle first: 0, +step, -step, +2 step,
/// -2 step, ..., and 180 degrees last when n is even. For n = 4 this is the paper's 0, +90, -90, 180
/// (so alpha lines up with Table III). Quaternions (cos(t/2), sin(t/2) a); the 180-degree element is
/// exactly (0, a). Throws std::invalid_argument for n < 1 or an axis that is zero or not finite.
std::vector<Quaternion> rotation_group(const Eigen::Vector3d& axis, int folds);

/// The dihedral group D_n (order 2n) with n-fold main axis a and a two-fold axis b perpendicular to it
/// (see the file comment). Throws std::invalid_argument for n < 1, a zero or non-finite axis, or b not
/// perpendicular to a within kAxisPerpendicularTolerance.
std::vector<Quaternion> dihedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis, int n);

/// T, O, I (orders 12, 24, 60) in the frame (a, b) of the file comment, identity first, then ordered
/// by rotation angle. The same errors as dihedral_group.
std::vector<Quaternion> tetrahedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis);
std::vector<Quaternion> octahedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis);
std::vector<Quaternion> icosahedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis);

/// A group by name: "C<n>", "D<n>" (n a decimal integer, 1 <= n <= kMaxGroupFolds), "T", "O", "I".
/// Throws std::invalid_argument naming what is wrong with the name or the axes.
inline constexpr int kMaxGroupFolds = 1000;
std::vector<Quaternion> symmetry_group(std::string_view name, const Eigen::Vector3d& main_axis,
                                       const Eigen::Vector3d& second_axis);

/// The most elements check_symmetry_group (and so p_S) takes: D_kMaxGroupFolds's 2 kMaxGroupFolds. The
/// finite rotation groups beyond order 60 are all cyclic or dihedral.
inline constexpr std::size_t kMaxSymmetryGroupOrder = 2 * kMaxGroupFolds;

/// "" if `elements` is a finite rotation group, otherwise what is wrong: more than
/// kMaxSymmetryGroupOrder elements, an element that is not unit
/// within kUnitNormTolerance, a first element that is not the identity, two elements that are one
/// rotation (q and -q are one), or a product s_i o s_j that is not an element (named with its indices
/// and value). Rotations are compared to kSymmetryToleranceDeg.
std::string check_symmetry_group(std::span<const Quaternion> elements);

}  // namespace bmm
