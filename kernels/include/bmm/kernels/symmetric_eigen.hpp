#pragma once
// Eigenvalues of small symmetric matrices, many at once: the kernel behind the Runnalls reducer's
// pair costs and bounds (engine/src/runnalls_*.cpp).
#include <cstddef>

namespace bmm {

/// The eigenvalues of `count` symmetric 4 x 4 matrices, each ascending, into
/// eigenvalues[4 k .. 4 k + 3] for matrix k.
///
/// Input: matrices[k] points to 16 doubles, column-major (the layout of Eigen::Matrix4d::data());
/// only the upper triangle (row <= column) is read. Any finite symmetric matrix is valid; count may
/// be 0. Unchecked (a per-pair hot path): null pointers, NaN or infinite entries are not detected.
///
/// Method: cyclic Jacobi (at most 20 sweeps), the matrices in groups of the SIMD width (one per
/// lane; the last group padded with copies of its first matrix). A rotation is skipped when
/// a_pq^2 <= 1e-32 |a_pp a_qq|, the criterion under which Jacobi keeps small eigenvalues of a
/// positive semi-definite matrix to high relative accuracy.
///
/// Accuracy, against a scalar double reference (Eigen::SelfAdjointEigenSolver): every eigenvalue
/// within 1e-13 max_k |lambda_k| (tests/test_symmetric_eigen.cpp); for positive semi-definite
/// matrices a few ulps of each eigenvalue.
///
/// Determinism: a skipped rotation leaves its lane exactly unchanged, and a lane that rotated
/// nothing in a sweep is unchanged by later sweeps, so each matrix's eigenvalues depend on that
/// matrix alone: the same bits whether it is passed alone, among others, or at any position.
void eigenvalues_symmetric_4x4(const double* const* matrices, std::size_t count, double* eigenvalues);

}  // namespace bmm
