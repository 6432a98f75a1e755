#pragma once
// Prediction for a moving object: the state moves by a known rotation u and process noise n between
// two views,
//
//   x_t = n_t o u_t o x_{t-1}        (Hamilton products, quaternions (w, x, y, z), world frame),
//
// n_t independent of x_{t-1}. For a Bingham x ~ B(K, V) the known rotation is exact: u o x =
// L(u) x with L(u) orthogonal, so u o x ~ B(K, L(u) V). The noise composition n o y is not a
// Bingham; it is replaced by the Bingham of the same second moment (the maximum-likelihood fit of
// that scatter matrix), whose moment is exact:
//
//   E[(n o y)(n o y)^T] = sum_{i,j} N_ij L(e_i) S L(e_j)^T,   N = E[n n^T], S = E[y y^T],
//
// because n o y = L(n) y = sum_i n_i L(e_i) y is bilinear in n and y. For the isotropic noise about
// the identity, B((kp, kp, kp), [e_x e_y e_z e_w]) with moments (b, b, b, a), a + 3 b = 1, and
// since sum_i L(e_i) S L(e_i)^T = trace(S) I (the e_i o y form an orthonormal basis for unit y),
// the sum collapses to
//
//   E[(n o y)(n o y)^T] = (1 - 4 b) S + b I:
//
// the noise moves the second moment towards the uniform distribution's I / 4, by the fraction 4 b.
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/fit.hpp"
#include "bmm/models/mixture.hpp"

#include <Eigen/Core>

namespace bmm {

/// L(q), the matrix of left multiplication: q o x = L(q) x for quaternions as (w, x, y, z) vectors.
/// Orthogonal for a unit q. Unchecked.
Eigen::Matrix4d left_multiplication_matrix(const Quaternion& q);

/// The distribution of u o x for x ~ b: exactly B(K, L(u) V). `u` must be a unit quaternion (within
/// kUnitNormTolerance; std::invalid_argument otherwise); it is normalized to full precision first.
Bingham rotated(const Bingham& b, const Quaternion& u);

/// Every component of `mixture` rotated by `u` (exact; the weights carried as weight(i) and
/// renormalized, as in predict() below), into `out` (storage reused; not `mixture`).
void rotated(const BinghamMixture& mixture, const Quaternion& u, BinghamMixture& out);

/// E[(n o y)(n o y)^T] for independent n and y with second moments `noise_scatter` = E[n n^T] and
/// `scatter` = E[y y^T] (the sum over i, j above). Symmetric, with trace(noise) trace(scatter).
/// Unchecked.
Eigen::Matrix4d composed_scatter(const Eigen::Matrix4d& noise_scatter, const Eigen::Matrix4d& scatter);

/// The options of the moment-matched fit in compose(): concentrations down to the normalizer's limit
/// (a peaked component composed with weak noise stays as peaked as the fit can represent).
inline FitOptions composition_fit_options() { return FitOptions{.min_kappa = kMinConcentration}; }

/// The Bingham with the second moment of n o y for n ~ noise, y ~ b, independent: the ML fit of
/// composed_scatter(noise.scatter(), b.scatter()). A uniform noise or a uniform b gives the uniform
/// distribution (exactly: the composed moment is then I / 4).
Bingham compose(const Bingham& noise, const Bingham& b, const FitOptions& fit = composition_fit_options());

/// One prediction step of a Bingham mixture: each component c becomes compose(noise, rotated(c, u));
/// the weights (and log-weights) are unchanged. `u` unit as in rotated().
BinghamMixture predict(const BinghamMixture& mixture, const Quaternion& u, const Bingham& noise,
                       const FitOptions& fit = composition_fit_options());
/// The same into `out` (its storage reused: no allocation when it has held or reserved
/// mixture.size() components), with the weights carried as weight(i) and renormalized (a weight that
/// underflowed to 0 stays 0). `out` must not be `mixture`; after an exception `out` is not a density
/// (assign it again).
void predict(const BinghamMixture& mixture, const Quaternion& u, const Bingham& noise, BinghamMixture& out,
             const FitOptions& fit = composition_fit_options());

}  // namespace bmm
