#pragma once
// Searching running sums: the inner step of a weighted (stratified) draw, as the sample-consensus
// fit draws its scoring subset (engine/src/consensus_candidates.cpp).
#include <cstddef>

namespace bmm {

/// The search of a weighted draw: the least k in [begin, end) with base + prefix[k] > t, or
/// end - 1 when there is none.
///
/// Requires begin < end and base + prefix[k] nondecreasing over [begin, end) (running weight sums);
/// t and base finite. Unchecked (one call per drawn sample). A register's sums are compared per
/// instruction (8 with AVX-512, 4 with AVX2, 2 with SSE2 and SSE4.2); the result is the same index as the
/// scalar scan on every target (an integer: no rounding).
std::size_t first_prefix_above(const double* prefix, std::size_t begin, std::size_t end, double base, double t);

}  // namespace bmm
