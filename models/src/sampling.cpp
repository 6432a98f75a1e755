#include "bmm/models/sampling.hpp"

#include "random_stream.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace bmm {

std::string SamplingOptions::validate() const {
  if (method != SamplingMethod::metropolis_hastings && method != SamplingMethod::exact)
    return "SamplingOptions.method must be metropolis_hastings or exact (got enum value " +
           std::to_string(static_cast<int>(method)) + ")";
  if (burn_in < 0 || burn_in > 1000000)
    return "SamplingOptions.burn_in must be in [0, 1000000] (got " + std::to_string(burn_in) + ")";
  if (thinning < 1 || thinning > 10000)
    return "SamplingOptions.thinning must be in [1, 10000] (got " + std::to_string(thinning) + ")";
  if (block_size < 1) return "SamplingOptions.block_size must be >= 1 (got 0)";
  return {};
}

namespace {

struct BlockCounts {
  std::uint64_t proposals = 0;
  std::uint64_t accepted = 0;
};

/// Everything a block needs, computed once per call: the basis and the eigenbasis parameters.
struct EigenbasisSetup {
  Eigen::Matrix4d V;             // columns v1..v4, v4 the mode
  std::array<double, 4> kappa;   // k1, k2, k3, k4 = 0
};

EigenbasisSetup eigenbasis_setup(const Bingham& b) {
  EigenbasisSetup s;
  s.V = b.basis();
  s.kappa = {b.kappa()[0], b.kappa()[1], b.kappa()[2], 0.0};
  return s;
}

void store(const Eigen::Matrix4d& V, const std::array<double, 4>& c,
           const MutableQuaternionSpan<double>& out, std::size_t i) {
  const Eigen::Vector4d q = V * Eigen::Vector4d(c[0], c[1], c[2], c[3]);
  out.w[i] = q[0];
  out.x[i] = q[1];
  out.y[i] = q[2];
  out.z[i] = q[3];
}

// --- Glover's independence Metropolis-Hastings -------------------------------------------------
//
// In the eigenbasis the proposal is y_i = sqrt(m_i) z_i, z ~ N(0, I), c = y / |y|. Then
// x^T S^-1 x = sum_i c_i^2 / m_i = |z|^2 / |y|^2, so with
//   w(x) = log B(x) - log g(x) + const = sum_i k_i c_i^2 + 2 log(|z|^2 / |y|^2)
// the acceptance ratio B(x') g(x) / (B(x) g(x')) is exp(w(x') - w(x)).
struct MetropolisSetup : EigenbasisSetup {
  std::array<double, 4> sqrt_m;
  double w_mode;  // w at the chain's start c = e4: k4 = 0 and x^T S^-1 x = 1 / m4
};

MetropolisSetup metropolis_setup(const Bingham& b) {
  MetropolisSetup s;
  static_cast<EigenbasisSetup&>(s) = eigenbasis_setup(b);
  const Eigen::Vector4d& m = b.moments();
  for (int i = 0; i < 4; ++i) s.sqrt_m[i] = std::sqrt(m[i]);
  s.w_mode = -2.0 * std::log(m[3]);
  return s;
}

BlockCounts metropolis_block(const MetropolisSetup& s, const SamplingOptions& options,
                             RandomStream& rng, const MutableQuaternionSpan<double>& out) {
  BlockCounts counts;
  std::array<double, 4> c = {0.0, 0.0, 0.0, 1.0};
  double w_current = s.w_mode;

  const auto step = [&] {
    std::array<double, 4> y;
    double z2 = 0.0, y2 = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double z = rng.normal();
      y[i] = s.sqrt_m[i] * z;
      z2 += z * z;
      y2 += y[i] * y[i];
    }
    const double inv_norm = 1.0 / std::sqrt(y2);
    double log_bingham = 0.0;
    for (int i = 0; i < 4; ++i) {
      y[i] *= inv_norm;
      log_bingham += s.kappa[i] * y[i] * y[i];
    }
    const double w_proposal = log_bingham + 2.0 * std::log(z2 / y2);
    const double log_ratio = w_proposal - w_current;
    ++counts.proposals;
    // Draw U only when the move is not certain; either way the stream use is fixed by (seed, block).
    if (log_ratio >= 0.0 || std::log(rng.uniform()) < log_ratio) {
      c = y;
      w_current = w_proposal;
      ++counts.accepted;
    }
  };

  for (int i = 0; i < options.burn_in; ++i) step();
  for (std::size_t n = 0; n < out.size(); ++n) {
    for (int t = 0; t < options.thinning; ++t) step();
    store(s.V, c, out, n);
  }
  return counts;
}

// --- Kent, Ganeiber & Mardia exact rejection sampler -------------------------------------------
//
// Target f*(x) = exp(-x^T Lambda x), envelope g*(x) = (x^T Omega x)^-2 with Omega = I + 2 Lambda / b;
// f* <= M* g* with M* = e^{-(4-b)/2} (4/b)^2, so x is accepted with probability
// f* / (M* g*) = exp(-t + (4-b)/2) ((b + 2t)/4)^2, t = x^T Lambda x (KGM 2018, sec. 4).
struct ExactSetup : EigenbasisSetup {
  std::array<double, 4> lambda;  // -k_i >= 0
  std::array<double, 4> sd;      // 1 / sqrt(1 + 2 lambda_i / b)
  double b = 4.0;
};

/// The b in [1, 4] with sum_{i=1..4} 1 / (b + 2 lambda_i) = 1, the envelope that maximizes the
/// acceptance rate. h(b) = sum 1/(b + 2 lambda_i) - 1 is convex and decreasing with h(1) >= 0 >= h(4),
/// so Newton from b = 1 climbs monotonically to the root; the bracket guards against rounding.
double envelope_parameter(const std::array<double, 4>& lambda) {
  if (std::all_of(lambda.begin(), lambda.end(), [](double l) { return l == 0.0; })) return 4.0;
  double lo = 1.0, hi = 4.0, b = 1.0;
  for (int iteration = 0; iteration < 200; ++iteration) {
    double h = -1.0, dh = 0.0;
    for (double l : lambda) {
      const double r = 1.0 / (b + 2.0 * l);
      h += r;
      dh -= r * r;
    }
    if (h > 0.0) lo = b; else hi = b;
    if (h == 0.0) break;
    double next = b - h / dh;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    if (std::abs(next - b) <= 1e-15 * b) {
      b = next;
      break;
    }
    b = next;
  }
  return b;
}

ExactSetup exact_setup(const Bingham& bingham) {
  ExactSetup s;
  static_cast<EigenbasisSetup&>(s) = eigenbasis_setup(bingham);
  for (int i = 0; i < 4; ++i) s.lambda[i] = -s.kappa[i];
  s.lambda[3] = 0.0;
  s.b = envelope_parameter(s.lambda);
  for (int i = 0; i < 4; ++i) s.sd[i] = 1.0 / std::sqrt(1.0 + 2.0 * s.lambda[i] / s.b);
  return s;
}

BlockCounts exact_block(const ExactSetup& s, RandomStream& rng,
                        const MutableQuaternionSpan<double>& out) {
  BlockCounts counts;
  const double log_bound_offset = 0.5 * (4.0 - s.b);
  for (std::size_t n = 0; n < out.size(); ++n) {
    std::array<double, 4> y;
    for (;;) {
      double y2 = 0.0, ly2 = 0.0;
      for (int i = 0; i < 4; ++i) {
        y[i] = s.sd[i] * rng.normal();
        const double yy = y[i] * y[i];
        y2 += yy;
        ly2 += s.lambda[i] * yy;
      }
      const double t = ly2 / y2;
      const double log_accept = -t + log_bound_offset + 2.0 * std::log((s.b + 2.0 * t) * 0.25);
      ++counts.proposals;
      if (std::log(rng.uniform()) < log_accept) {
        const double inv_norm = 1.0 / std::sqrt(y2);
        for (double& v : y) v *= inv_norm;
        break;
      }
    }
    ++counts.accepted;
    store(s.V, y, out, n);
  }
  return counts;
}

template <class Setup, class BlockFunction>
SamplingSummary run_blocks(const Setup& setup, std::uint64_t seed,
                           const MutableQuaternionSpan<double>& out, const SamplingOptions& options,
                           BlockFunction block_function) {
  const std::size_t n = out.size();
  const std::size_t n_blocks = (n + options.block_size - 1) / options.block_size;
  std::vector<BlockCounts> counts(n_blocks);
  tbb::parallel_for(std::size_t{0}, n_blocks, [&](std::size_t block) {
    const std::size_t begin = block * options.block_size;
    const std::size_t count = std::min(options.block_size, n - begin);
    RandomStream rng(seed, options.first_stream + block);
    counts[block] = block_function(setup, rng, out.subspan(begin, count));
  });
  SamplingSummary summary;
  summary.method = options.method;
  summary.samples = n;
  summary.blocks = n_blocks;
  for (const BlockCounts& c : counts) {
    summary.proposals += c.proposals;
    summary.accepted += c.accepted;
  }
  return summary;
}

}  // namespace

SamplingSummary sample(const Bingham& b, std::uint64_t seed, MutableQuaternionSpan<double> out,
                       const SamplingOptions& options) {
  if (const std::string error = options.validate(); !error.empty())
    throw std::invalid_argument(error);
  if (out.x.size() != out.w.size() || out.y.size() != out.w.size() ||
      out.z.size() != out.w.size())
    throw std::invalid_argument("sample: the output spans w, x, y, z must have equal lengths (got " +
                                std::to_string(out.w.size()) + ", " + std::to_string(out.x.size()) +
                                ", " + std::to_string(out.y.size()) + ", " +
                                std::to_string(out.z.size()) + ")");
  if (options.method == SamplingMethod::metropolis_hastings) {
    return run_blocks(metropolis_setup(b), seed, out, options,
                      [&options](const MetropolisSetup& s, RandomStream& rng,
                                 const MutableQuaternionSpan<double>& block_out) {
                        return metropolis_block(s, options, rng, block_out);
                      });
  }
  return run_blocks(exact_setup(b), seed, out, options,
                    [](const ExactSetup& s, RandomStream& rng,
                       const MutableQuaternionSpan<double>& block_out) {
                      return exact_block(s, rng, block_out);
                    });
}

QuaternionArray<double> sample(const Bingham& b, std::size_t n, std::uint64_t seed,
                               const SamplingOptions& options) {
  if (const std::string error = options.validate(); !error.empty())
    throw std::invalid_argument(error);
  QuaternionArray<double> samples(n);
  sample(b, seed, samples.mutable_view(), options);
  return samples;
}

}  // namespace bmm
