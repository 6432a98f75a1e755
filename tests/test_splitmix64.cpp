// bmm::splitmix64 (bmm/kernels/random.hpp) against the reference generator's first outputs for seed 0
// (state advanced by 0x9E3779B97F4A7C15 per output, then mixed: splitmix64(k * golden) is output k + 1).
#include "bmm/kernels/random.hpp"

#include <doctest/doctest.h>

#include <cstdint>

TEST_CASE("splitmix64 gives the reference sequence of seed 0") {
  constexpr std::uint64_t golden = 0x9E3779B97F4A7C15ull;
  static_assert(bmm::splitmix64(0) == 0xE220A8397B1DCDAFull);  // usable in constant expressions
  CHECK(bmm::splitmix64(0) == 0xE220A8397B1DCDAFull);
  CHECK(bmm::splitmix64(golden) == 0x6E789E6AA1B965F4ull);
  CHECK(bmm::splitmix64(2 * golden) == 0x06C45D188009454Full);
}
