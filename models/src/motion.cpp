#include "bmm/models/motion.hpp"

#include "checks.hpp"

#include <array>
#include <vector>

namespace bmm {
namespace {

// L(e_i) for the basis quaternions e_0 = 1, e_1 = i, e_2 = j, e_3 = k.
const std::array<Eigen::Matrix4d, 4>& basis_left_matrices() {
  static const std::array<Eigen::Matrix4d, 4> matrices = [] {
    std::array<Eigen::Matrix4d, 4> m;
    for (int i = 0; i < 4; ++i) m[i] = left_multiplication_matrix(Quaternion::from_wxyz(Eigen::Vector4d::Unit(i)));
    return m;
  }();
  return matrices;
}

}  // namespace

Eigen::Matrix4d left_multiplication_matrix(const Quaternion& q) {
  // Rows: the w, x, y, z parts of q o x (the Hamilton product) as linear forms in x.
  Eigen::Matrix4d L;
  L << q.w, -q.x, -q.y, -q.z,
       q.x,  q.w, -q.z,  q.y,
       q.y,  q.z,  q.w, -q.x,
       q.z, -q.y,  q.x,  q.w;
  return L;
}

Bingham rotated(const Bingham& b, const Quaternion& u) {
  const Quaternion t = models_detail::checked_unit(u, "rotated", "rotation u");
  if (b.is_uniform()) return b;
  return Bingham(b.kappa(), left_multiplication_matrix(t) * b.basis());
}

void rotated(const BinghamMixture& mixture, const Quaternion& u, BinghamMixture& out) {
  if (&out == &mixture) throw std::invalid_argument("rotated: out must not be the input mixture");
  const Quaternion t = models_detail::checked_unit(u, "rotated", "rotation u");
  out.clear_for_assignment();
  for (std::size_t i = 0; i < mixture.size(); ++i) out.append(mixture.weight(i), rotated(mixture.component(i), t));
  out.finish_assignment();
}

Eigen::Matrix4d composed_scatter(const Eigen::Matrix4d& noise_scatter, const Eigen::Matrix4d& scatter) {
  const auto& L = basis_left_matrices();
  Eigen::Matrix4d out = Eigen::Matrix4d::Zero();
  for (int i = 0; i < 4; ++i) {
    const Eigen::Matrix4d LS = L[i] * scatter;
    for (int j = 0; j < 4; ++j) out.noalias() += noise_scatter(i, j) * (LS * L[j].transpose());
  }
  return 0.5 * (out + out.transpose());  // symmetric to the last bit
}

Bingham compose(const Bingham& noise, const Bingham& b, const FitOptions& fit) {
  if (noise.is_uniform() || b.is_uniform()) return Bingham::uniform();
  const Eigen::Matrix4d S = composed_scatter(noise.scatter(), b.scatter());
  return fit_bingham(S / S.trace(), fit);
}

BinghamMixture predict(const BinghamMixture& mixture, const Quaternion& u, const Bingham& noise,
                       const FitOptions& fit) {
  const Quaternion t = models_detail::checked_unit(u, "predict", "rotation u");
  std::vector<Bingham> components;
  components.reserve(mixture.size());
  for (const Bingham& c : mixture.components()) components.push_back(compose(noise, rotated(c, t), fit));
  return BinghamMixture::from_log_weights(mixture.log_weights(), std::move(components));
}

void predict(const BinghamMixture& mixture, const Quaternion& u, const Bingham& noise, BinghamMixture& out,
             const FitOptions& fit) {
  if (&out == &mixture) throw std::invalid_argument("predict: out must not be the input mixture");
  const Quaternion t = models_detail::checked_unit(u, "predict", "rotation u");
  out.clear_for_assignment();
  for (std::size_t i = 0; i < mixture.size(); ++i)
    out.append(mixture.weight(i), compose(noise, rotated(mixture.component(i), t), fit));
  out.finish_assignment();
}

}  // namespace bmm
