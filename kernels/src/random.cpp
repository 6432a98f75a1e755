#include "bmm/kernels/random.hpp"

#include "random_stream.hpp"

namespace bmm {

void fill_uniform(std::uint64_t seed, std::uint64_t stream, std::span<double> out) {
  RandomStream rng(seed, stream);
  for (double& u : out) u = rng.uniform();
}

void fill_standard_normal(std::uint64_t seed, std::uint64_t stream, std::span<double> out) {
  RandomStream rng(seed, stream);
  for (double& z : out) z = rng.normal();
}

}  // namespace bmm
