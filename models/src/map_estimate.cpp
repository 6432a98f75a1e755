#include "bmm/models/map_estimate.hpp"
#include "bmm/models/warm_up.hpp"

#include "format_number.hpp"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace bmm {

std::string RefineOptions::validate() const {
  if (max_iterations < 0 || max_iterations > 10000)
    return "RefineOptions.max_iterations must be in [0, 10000] (got " + std::to_string(max_iterations) + ")";
  if (!(step_tolerance > 0 && std::isfinite(step_tolerance)))
    return "RefineOptions.step_tolerance must be finite and > 0 (got " + detail::format_number(step_tolerance) + ")";
  return {};
}

std::string MapOptions::validate() const {
  if (samples < 1) return "MapOptions.samples must be >= 1 (got 0)";
  if (samples > std::vector<double>().max_size())
    return "MapOptions.samples = " + std::to_string(samples) + " is too many (its buffers would not fit size_t)";
  if (const std::string e = sampling.validate(); !e.empty()) return "MapOptions.sampling: " + e;
  if (const std::string e = refinement.validate(); !e.empty()) return "MapOptions.refinement: " + e;
  if (ranking_precision != Precision::float32 && ranking_precision != Precision::float64)
    return "MapOptions.ranking_precision must be float32 or float64 (got enum value " +
           std::to_string(static_cast<int>(ranking_precision)) + ")";
  return {};
}

namespace {

constexpr double kMinusInf = -std::numeric_limits<double>::infinity();

/// The components of nonzero weight as (A_i, o_i = log alpha_i - log F_i); reuses the capacity.
void fill_tables(const BinghamMixture& m, std::vector<Eigen::Matrix4d>& A, std::vector<double>& o) {
  A.clear();
  o.clear();
  for (std::size_t i = 0; i < m.size(); ++i) {
    const double lw = m.log_weights()[i];
    if (lw == kMinusInf) continue;
    A.push_back(m.component(i).parameter_matrix());
    o.push_back(lw - m.component(i).log_normalizer());
  }
}

double log_bmm(const std::vector<Eigen::Matrix4d>& A, const std::vector<double>& o, const Eigen::Vector4d& q) {
  double top = kMinusInf;
  for (std::size_t i = 0; i < A.size(); ++i) top = std::max(top, q.dot(A[i] * q) + o[i]);
  double sum = 0;
  for (std::size_t i = 0; i < A.size(); ++i) sum += std::exp(q.dot(A[i] * q) + o[i] - top);
  return top + std::log(sum);
}

Eigen::Vector4d canonical(const Eigen::Vector4d& q) { return q[0] < 0 ? Eigen::Vector4d(-q) : q; }

RefinedMode refine(const std::vector<Eigen::Matrix4d>& A, const std::vector<double>& o, const Eigen::Vector4d& start,
                   const RefineOptions& options) {
  Eigen::Vector4d q = start.normalized();
  double f = log_bmm(A, o, q);
  RefinedMode r;
  r.start_log_density = f;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    // Responsibilities, gradient and Hessian at q.
    double top = kMinusInf;
    for (std::size_t i = 0; i < A.size(); ++i) top = std::max(top, q.dot(A[i] * q) + o[i]);
    double total = 0;
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    for (std::size_t i = 0; i < A.size(); ++i) {
      const Eigen::Vector4d Aq = A[i] * q;
      const double p = std::exp(q.dot(Aq) + o[i] - top);
      total += p;
      g += (2 * p) * Aq;
      H += (2 * p) * A[i] + (4 * p) * Aq * Aq.transpose();
    }
    g /= total;
    H = H / total - g * g.transpose();
    // Tangent basis q o i, q o j, q o k.
    const Quaternion qq = Quaternion::from_wxyz(q);
    Eigen::Matrix<double, 4, 3> T;
    T.col(0) = (qq * Quaternion(0, 1, 0, 0)).wxyz();
    T.col(1) = (qq * Quaternion(0, 0, 1, 0)).wxyz();
    T.col(2) = (qq * Quaternion(0, 0, 0, 1)).wxyz();
    const Eigen::Vector3d gT = T.transpose() * g;
    const Eigen::Matrix3d HT = T.transpose() * H * T - q.dot(g) * Eigen::Matrix3d::Identity();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (HT + HT.transpose()));
    const double lambda_max = eig.eigenvalues().cwiseAbs().maxCoeff();
    Eigen::Vector3d d = gT;  // H_T = 0: plain gradient direction (then capped and line-searched)
    if (lambda_max > 0) {
      const double floor = 1e-12 * lambda_max;
      const Eigen::Vector3d c = eig.eigenvectors().transpose() * gT;
      d = eig.eigenvectors() * c.cwiseQuotient(eig.eigenvalues().cwiseAbs().cwiseMax(floor));
    }
    const double newton_length = d.norm();
    const bool small = newton_length < options.step_tolerance;
    if (newton_length > RefineOptions::kMaxStepRadians) d *= RefineOptions::kMaxStepRadians / newton_length;
    bool accepted = false;
    for (int halving = 0; halving < 40 && d.norm() > 0; ++halving, d *= 0.5) {
      const Eigen::Vector4d v = T * d;
      const double theta = v.norm();
      const Eigen::Vector4d candidate = (std::cos(theta) * q + (std::sin(theta) / theta) * v).normalized();
      const double fc = log_bmm(A, o, candidate);
      if (fc > f) {  // strict: at the maximum no step is accepted, and the loop ends
        q = candidate;
        f = fc;
        accepted = true;
        break;
      }
    }
    r.iterations = iteration + 1;
    if (small) {
      r.converged = true;
      break;
    }
    if (!accepted) {
      // No step along the ascent direction increases f: flat to rounding, i.e. at the maximum.
      r.converged = true;
      break;
    }
  }
  r.mode = Quaternion::from_wxyz(canonical(q));
  r.log_density = f;
  return r;
}

void check_start(const Quaternion& start) {
  const Eigen::Vector4d v = start.wxyz();
  if (!is_direction(v))
    throw std::invalid_argument("refine_mode: the start quaternion (" + detail::format_number(v[0]) + ", " +
                                detail::format_number(v[1]) + ", " + detail::format_number(v[2]) + ", " +
                                detail::format_number(v[3]) + ") must be finite and nonzero");
}

}  // namespace

RefinedMode refine_mode(const BinghamMixture& m, const Quaternion& start, const RefineOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  if (m.empty()) throw std::logic_error("refine_mode: the mixture is empty");
  check_start(start);
  std::vector<Eigen::Matrix4d> A;
  std::vector<double> o;
  fill_tables(m, A, o);
  // refine() normalizes; a start whose |q|^2 overflows or underflows is scaled to unit first.
  Eigen::Vector4d s = start.wxyz();
  if (const double n2 = s.squaredNorm(); !(std::isfinite(n2) && n2 >= std::numeric_limits<double>::min()))
    s = safe_normalized(s);
  return refine(A, o, s, options);
}

MapEstimator::MapEstimator(const MapOptions& options) : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
}

void MapEstimator::reserve(std::size_t max_components) {
  const std::size_t n = options_.samples;
  samples_.resize(n);  // zero-filled: the pages written, not just mapped
  log_density_.resize(n);
  counts_.reserve(max_components);
  A_.reserve(max_components);
  offsets_.reserve(max_components);
  warm_up_threads();  // the calling arena's threads (estimate() is parallel in it)
}

MapEstimate MapEstimator::estimate(const BinghamMixture& m, std::uint64_t seed) {
  if (m.empty()) throw std::logic_error("MapEstimator::estimate: the mixture is empty");
  const std::size_t n = options_.samples;
  samples_.resize(n);
  log_density_.resize(n);
  counts_.resize(m.size());
  sample(m, seed, samples_.mutable_view(), counts_, options_.sampling);
  m.log_density(samples_.view(), std::span<double>(log_density_), options_.ranking_precision);

  // Arg-max; ties (and the reduction order) resolved towards the lowest index, so the result does
  // not depend on how TBB splits the range.
  struct Best {
    double value;
    std::size_t index;
  };
  const auto better = [](const Best& a, const Best& b) {
    if (a.value != b.value) return a.value > b.value ? a : b;
    return a.index < b.index ? a : b;
  };
  const Best best = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 4096), Best{kMinusInf, n},
      [&](const tbb::blocked_range<std::size_t>& r, Best b) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          if (log_density_[i] > b.value) b = {log_density_[i], i};  // strict: first maximum in the range
        return b;
      },
      better);
  const std::size_t index = best.index < n ? best.index : 0;  // all -inf/NaN cannot happen for a valid mixture

  MapEstimate out;
  out.best_sample = samples_[index];
  out.best_sample_log_density = log_density_[index];
  out.mode = Quaternion::from_wxyz(canonical(out.best_sample.wxyz()));
  fill_tables(m, A_, offsets_);
  if (options_.refine) {
    const RefinedMode r = refine(A_, offsets_, out.best_sample.wxyz(), options_.refinement);
    out.mode = r.mode;
    out.log_density = r.log_density;
    out.refine_iterations = r.iterations;
    out.converged = r.converged;
  } else {
    out.log_density = log_bmm(A_, offsets_, out.mode.wxyz());
  }
  return out;
}

}  // namespace bmm
