// Step 3 of a sample-consensus round (bmm/engine/mixture_fit.hpp): every remaining sample is an
// inlier (log b > tau) or an outlier of the round's candidate b. The inliers' moments give the
// component; the outliers, compacted block by block, are the next round's samples.
#include "consensus.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstddef>
#include <span>

namespace bmm::fit_impl {
namespace {

/// Block b's outliers (l[j] <= threshold; n_in inliers among its count) to the same block of
/// `dst`, with their weights and running sums; sets dst's count and weight of the block and
/// returns that weight.
double move_outliers(const Blocks& src, bool weighted, std::size_t b, const double* l, double threshold,
                     std::size_t n_in, BlockBuffer& dst) {
  const std::size_t begin = b * kBlock, count = src.count[b];
  const QuaternionSpan<double> qb = src.q.subspan(begin, count);
  // Outliers to the next buffer: a plain copy when the block has no inlier (blocks of other
  // components), nothing when it has no outlier, else a branch-free compaction (every sample
  // is written to the next outlier slot k <= begin + j, which advances only past outliers).
  double* ow = dst.q.w().data();
  double* ox = dst.q.x().data();
  double* oy = dst.q.y().data();
  double* oz = dst.q.z().data();
  double* wo = weighted ? dst.weight.data() : nullptr;
  double* po = weighted ? dst.prefix.data() : nullptr;
  const double* wi = weighted ? src.w.data() + begin : nullptr;
  std::size_t k = begin;
  double outlier_weight = 0;
  if (n_in == 0) {
    std::copy_n(qb.w.data(), count, ow + begin);
    std::copy_n(qb.x.data(), count, ox + begin);
    std::copy_n(qb.y.data(), count, oy + begin);
    std::copy_n(qb.z.data(), count, oz + begin);
    if (weighted) {
      std::copy_n(wi, count, wo + begin);
      std::copy_n(src.prefix.data() + begin, count, po + begin);  // the same block: the same sums
    }
    k = begin + count;
    outlier_weight = weighted ? src.block_weight[b] : static_cast<double>(count);
  } else if (n_in < count) {
    const double *iw = qb.w.data(), *ix = qb.x.data(), *iy = qb.y.data(), *iz = qb.z.data();
    if (weighted) {
      for (std::size_t j = 0; j < count; ++j) {
        const bool out = !(l[j] > threshold);
        ow[k] = iw[j], ox[k] = ix[j], oy[k] = iy[j], oz[k] = iz[j];
        wo[k] = wi[j];
        // Adds exactly 0 for an inlier (weights are finite): no branch on the classification.
        outlier_weight += wi[j] * static_cast<double>(out);
        po[k] = outlier_weight;  // final once k moves on: the running sum up to this outlier
        k += out;
      }
    } else {
      for (std::size_t j = 0; j < count; ++j) {
        ow[k] = iw[j], ox[k] = ix[j], oy[k] = iy[j], oz[k] = iz[j];
        k += !(l[j] > threshold);
      }
      outlier_weight = static_cast<double>(k - begin);
    }
  }
  dst.count[b] = k - begin;
  dst.block_weight[b] = outlier_weight;
  return outlier_weight;
}

/// Block b of `src`: its inliers' moments and outlier weight into work.blocks[b], its outliers to
/// the same block of `dst`.
void classify_block(ConsensusWorkspace& work, const Blocks& src, bool weighted,
                    const QuadraticFormCoefficients<double>& coef, double tau, BlockBuffer& dst, std::size_t b) {
  const std::size_t begin = b * kBlock, count = src.count[b];
  if (count == 0) return;
  ConsensusWorkspace::Scratch& scratch = work.local();
  scratch.log_density.resize(kBlock);
  scratch.factor.resize(kBlock);
  const QuaternionSpan<double> qb = src.q.subspan(begin, count);
  bingham_log_density<double>(coef, qb, std::span<double>(scratch.log_density.data(), count));
  const double* l = scratch.log_density.data();
  double* f = scratch.factor.data();
  const double threshold = tau;  // a local: stores through f cannot change it, so the loops vectorize
  std::size_t n_in = 0;
  if (weighted) {
    const double* wi = src.w.data() + begin;
    for (std::size_t j = 0; j < count; ++j) {
      f[j] = l[j] > threshold ? wi[j] : 0.0;
      n_in += l[j] > threshold;
    }
  } else {
    for (std::size_t j = 0; j < count; ++j) {
      f[j] = l[j] > threshold ? 1.0 : 0.0;
      n_in += l[j] > threshold;
    }
  }
  const double outlier_weight = move_outliers(src, weighted, b, l, threshold, n_in, dst);
  ConsensusWorkspace::BlockResult& r = work.blocks[b];
  accumulate_moments(qb, scratch.factor.data(), r.inliers);
  r.outlier_weight = outlier_weight;
}

}  // namespace

Moments classify(ConsensusWorkspace& work, const Blocks& src, bool weighted, const QuadraticFormCoefficients<double>& coef,
                 double tau, BlockBuffer& dst, double& outlier_weight) {
  const std::size_t nb = src.count.size();
  dst.reserve(nb, weighted);
  work.blocks.assign(nb, {});
  tbb::parallel_for(std::size_t{0}, nb,
                    [&](std::size_t b) { classify_block(work, src, weighted, coef, tau, dst, b); });
  Moments inliers;
  outlier_weight = 0;
  for (const auto& r : work.blocks) {
    inliers.add(r.inliers);
    outlier_weight += r.outlier_weight;
  }
  return inliers;
}

double inlier_region_share(ConsensusWorkspace& work, const QuadraticFormCoefficients<double>& coef, double tau) {
  bingham_log_density<double>(coef, work.reference.view(), work.reference_log_density);
  std::size_t inside = 0;
  for (double l : work.reference_log_density) inside += l > tau;
  const double rho = static_cast<double>(inside) / static_cast<double>(work.reference_log_density.size());
  return rho;
}

}  // namespace bmm::fit_impl
