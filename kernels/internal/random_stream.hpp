#pragma once
// Private: a PCG64 random stream with our own uniform and normal transforms.
//
// Every variate is a fixed function of (seed, stream) and of the order of calls, on every
// platform and standard library: the 64-bit outputs come from pcg64 (PCG XSL-RR 128/64, stream
// selected by `pcg64 rng(seed, stream)`), and the transforms below are ours, not <random>'s
// distributions, whose algorithms differ between libstdc++, libc++ and MSVC.
// Header-only so the per-sample loops inline it; not part of the public API (pcg stays private).
#include <pcg_random.hpp>

#include <cmath>
#include <cstdint>

namespace bmm {

class RandomStream {
 public:
  RandomStream(std::uint64_t seed, std::uint64_t stream) : rng_(seed, stream) {}

  /// Raw 64 random bits.
  std::uint64_t next_u64() { return rng_(); }

  /// Uniform on the open interval (0, 1): k 2^-53 with k the top 53 bits of one output, k = 0
  /// redrawn (probability 2^-53), so the value is never 0 (log U is finite) nor 1.
  double uniform() {
    std::uint64_t k;
    do {
      k = rng_() >> 11;
    } while (k == 0);
    return static_cast<double>(k) * 0x1p-53;
  }

  /// Standard normal by Marsaglia's polar method: (u, v) uniform in the unit disc (u, v = 2U - 1,
  /// rejected unless 0 < s = u^2 + v^2 < 1), then u f and v f with f = sqrt(-2 log s / s) are two
  /// independent N(0, 1). The second is kept for the next call.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;  // exact: 2 k 2^-53 - 1 needs at most 53 bits
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

 private:
  pcg64 rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace bmm
