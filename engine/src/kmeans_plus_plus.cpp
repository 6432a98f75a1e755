// EM's k-means++ initialization (EmInitialization::kmeans_plus_plus, bmm/engine/mixture_fit.hpp).
#include "em.hpp"
#include "random_stream.hpp"

#include <algorithm>
#include <cstddef>
#include <utility>
#include <vector>

namespace bmm::fit_impl {

namespace {

/// The subsample into work.subsample[0, m): all samples if few, else stratified draws proportional
/// to weight; returns m.
std::size_t draw_subsample(EmWorkspace& work, const Source& src, double total_weight, const EmOptions& o,
                           RandomStream& rng) {
  const std::size_t n = src.size();
  const std::size_t m = std::min(n, o.init_samples);
  if (work.subsample.size() < m) work.subsample.resize(m);
  work.subsample_weight.resize(m);
  auto sub = work.subsample.mutable_view();
  if (n <= o.init_samples) {
    for (std::size_t i = 0; i < n; ++i) {
      sub.set(i, src.q[i]);
      work.subsample_weight[i] = src.weight(i);
    }
  } else {
    std::size_t i = 0;
    double cumulative = src.weight(0);
    for (std::size_t j = 0; j < m; ++j) {
      const double t = (static_cast<double>(j) + rng.uniform()) / static_cast<double>(m) * total_weight;
      while (cumulative <= t && i + 1 < n) cumulative += src.weight(++i);
      sub.set(j, src.q[i]);
      work.subsample_weight[j] = 1.0;
    }
  }
  return m;
}

/// k-means++ centres among the subsample S (weights work.subsample_weight), at most o.components.
std::vector<Quaternion> seed_centres(EmWorkspace& work, QuaternionSpan<double> S, const EmOptions& o, RandomStream& rng) {
  const std::size_t m = S.size();
  auto draw = [&](const std::vector<double>& mass) {
    double total = 0;
    for (double v : mass) total += v;
    if (!(total > 0)) return m;  // nothing left to draw: every sample sits on a centre
    const double t = rng.uniform() * total;
    double c = 0;
    for (std::size_t j = 0; j < m; ++j)
      if ((c += mass[j]) > t) return j;
    return m - 1;
  };
  std::vector<Quaternion> centres;
  std::vector<double> mass(work.subsample_weight);
  work.distance.assign(m, 1.0);
  for (int k = 0; k < o.components; ++k) {
    const std::size_t j = draw(mass);
    if (j == m) break;
    const Quaternion c = S[j];
    centres.push_back(c);
    for (std::size_t i = 0; i < m; ++i) {
      const double d = S[i].dot(c);
      work.distance[i] = std::min(work.distance[i], std::max(0.0, 1.0 - d * d));
      mass[i] = work.subsample_weight[i] * work.distance[i];
    }
  }
  return centres;
}

/// One hard assignment of the subsample to its nearest centre: the clusters' moments.
std::vector<Moments> assign_to_centres(const EmWorkspace& work, QuaternionSpan<double> S,
                                       const std::vector<Quaternion>& centres) {
  const std::size_t m = S.size();
  std::vector<Moments> clusters(centres.size());
  for (std::size_t i = 0; i < m; ++i) {
    std::size_t best = 0;
    double best_d = -1;
    for (std::size_t c = 0; c < centres.size(); ++c) {
      const double d = S[i].dot(centres[c]);
      if (d * d > best_d) {
        best_d = d * d;
        best = c;
      }
    }
    const double f = work.subsample_weight[i];
    const Quaternion q = S[i];
    const double v[10] = {q.w * q.w, q.w * q.x, q.w * q.y, q.w * q.z, q.x * q.x,
                          q.x * q.y, q.x * q.z, q.y * q.y, q.y * q.z, q.z * q.z};
    for (int k = 0; k < 10; ++k) clusters[best].s[k] += f * v[k];
    clusters[best].weight += f;
    clusters[best].count += f > 0;
  }
  return clusters;
}

}  // namespace

/// k-means++ seeding (Arthur & Vassilvitskii 2007) on a stratified subsample with the sign-free
/// distance d(q, c) = 1 - (q . c)^2 = sin^2 of half the rotation angle between q and c, which plays
/// the role of the squared distance: each new centre is drawn with probability proportional to
/// w_j min_c d(q_j, c). One hard assignment to the nearest centre, then an ML fit per cluster.
BinghamMixture kmeans_plus_plus(EmWorkspace& work, const Source& src, double total_weight, const EmOptions& o,
                                std::uint64_t seed, int restart) {
  RandomStream rng(seed, kEmStreamBase + static_cast<std::uint64_t>(restart));
  const std::size_t m = draw_subsample(work, src, total_weight, o, rng);
  const QuaternionSpan<double> S = work.subsample.view().subspan(0, m);
  const std::vector<Quaternion> centres = seed_centres(work, S, o, rng);
  const std::vector<Moments> clusters = assign_to_centres(work, S, centres);
  std::vector<double> weights;
  std::vector<Bingham> components;
  for (const Moments& c : clusters) {
    if (!(c.weight > 0)) continue;
    components.push_back(fit_bingham(c.scatter(), o.fit));
    weights.push_back(c.weight);
  }
  if (o.uniform_component) {
    double sum = 0;
    for (double w : weights) sum += w;
    for (double& w : weights) w *= (1 - o.initial_uniform_weight) / sum;
    weights.push_back(o.initial_uniform_weight);
    components.push_back(Bingham::uniform());
  }
  return BinghamMixture::from_unnormalized(std::move(weights), std::move(components));
}

}  // namespace bmm::fit_impl
