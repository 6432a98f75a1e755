#pragma once
// Private to the EM fitter (em_fit.cpp, kmeans_plus_plus.cpp; the algorithm is at the top of
// bmm/engine/mixture_fit.hpp): its work space and its k-means++ initialization.
#include "mixture_fit_support.hpp"

#include <tbb/enumerable_thread_specific.h>

#include <cstdint>
#include <vector>

namespace bmm::fit_impl {

struct EmWorkspace {
  struct Scratch {
    AlignedVector<double> buffer;  // components x kBlock log-densities, then responsibilities
    AlignedVector<double> weight;  // kBlock sample weights, zero-padded
    std::vector<unsigned char> reached;  // per component: some r_c of the block is nonzero
  };
  tbb::enumerable_thread_specific<Scratch> scratch;
  std::vector<double> block_sums;  // per block: components x 11 moments, uniform share, log-likelihood
  QuaternionArray<double> subsample;
  std::vector<double> subsample_weight, distance;
  std::vector<InputBlock> input_blocks;
};

/// k-means++ seeding of o.components centres (restart `restart`: its own PCG stream of `seed`),
/// one hard assignment, an ML fit per cluster, and the uniform component (kmeans_plus_plus.cpp).
BinghamMixture kmeans_plus_plus(EmWorkspace& work, const Source& src, double total_weight, const EmOptions& o,
                                std::uint64_t seed, int restart);

}  // namespace bmm::fit_impl
