#include "bmm/engine/particle_resampler.hpp"

#include "bmm/kernels/compaction.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <stdexcept>
#include <string>

namespace bmm {

SchemeResampler::SchemeResampler(const ResamplingOptions& options) : resampler_(options) {}

void SchemeResampler::reserve(std::size_t particles) {
  // The compaction works in the resampler's blocks (their distinct ancestors are counted with the
  // copies); its output is in particle order whatever the blocks.
  const std::size_t block = resampler_.options().block_size;
  const std::size_t blocks = (particles + block - 1) / block;
  if (ancestors_.size() < particles + blocks) {
    ancestors_.resize(particles + blocks);  // + one scratch slot per block (the compaction's last write)
    multiplicity_.resize(particles + blocks);
  }
  if (offspring_.size() < particles) offspring_.resize(particles);
  if (block_offsets_.size() < blocks + 1) block_offsets_.resize(blocks + 1);
  resampler_.reserve(particles, particles);
  reserved_ = std::max(reserved_, particles);
}

ResampledSet SchemeResampler::resample(QuaternionSpan<double> particles, std::span<const double> log_weights,
                                       std::uint64_t seed) {
  const std::size_t m = particles.size();
  if (log_weights.size() != m)
    throw std::invalid_argument("SchemeResampler::resample: " + std::to_string(log_weights.size()) +
                                " log-weights for " + std::to_string(m) + " particles (expected one per particle)");
  if (m > reserved_) reserve(m);  // more particles than ever before
  const std::span<std::uint32_t> offspring(offspring_.data(), m);
  summary_ = resampler_.offspring_counts(log_weights, seed, 0, m, offspring);
  // The resampled set as (distinct ancestor, copy count), in particle order: the resampler counted
  // each block's ancestors; their offsets in block order, then each block writes its own.
  const std::size_t block = resampler_.options().block_size;
  const std::size_t blocks = (m + block - 1) / block;
  const std::span<const std::size_t> per_block = resampler_.distinct_per_block();
  block_offsets_[0] = 0;
  for (std::size_t b = 0; b < blocks; ++b) block_offsets_[b + 1] = block_offsets_[b] + per_block[b];
  const std::size_t distinct = block_offsets_[blocks];
  oneapi::tbb::parallel_for(oneapi::tbb::blocked_range<std::size_t>(0, blocks, 1),
                            [&](const oneapi::tbb::blocked_range<std::size_t>& range) {
                              for (std::size_t b = range.begin(); b != range.end(); ++b)
                                compact_copied_particles(offspring_.data(), particles, b * block,
                                                         std::min(m, (b + 1) * block), block_offsets_[b],
                                                         block_offsets_[b + 1], m + b, ancestors_.mutable_view(),
                                                         multiplicity_.data());
                            });
  return {ancestors_.view().subspan(0, distinct), std::span<const double>(multiplicity_.data(), distinct)};
}

std::unique_ptr<ParticleResampler> make_particle_resampler(const ResamplingOptions& options) {
  return std::make_unique<SchemeResampler>(options);
}

}  // namespace bmm
