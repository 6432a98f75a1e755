#include "bmm/engine/reduction.hpp"

#include "format_number.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>

#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

namespace bmm {
namespace {

using detail::format_number;

/// The merged scatter (w_a S_a + w_b S_b) / (w_a + w_b), symmetrized; the one expression both the
/// cost and the merge use, so a merge realizes exactly the moments its cost was computed for.
Eigen::Matrix4d merged_scatter(double w_a, const Eigen::Matrix4d& S_a, double w_b, const Eigen::Matrix4d& S_b) {
  const double total = w_a + w_b;
  const Eigen::Matrix4d S = (w_a / total) * S_a + (w_b / total) * S_b;
  return 0.5 * (S + S.transpose());
}

using Batch = xsimd::batch<double>;

/// Eigenvalues of up to Batch::size symmetric 4 x 4 matrices at once (one per SIMD lane), each
/// ascending: cyclic Jacobi (~5 sweeps). Faster than Eigen's tridiagonal QR at this size (see
/// bench/README.md), and accurate to a few ulps of each eigenvalue for the positive semi-definite
/// scatters (a rotation is skipped only when a_pq^2 <= eps^2 |a_pp a_qq|, the criterion under which
/// Jacobi keeps small eigenvalues to high relative accuracy). A lane whose rotation is skipped gets
/// the identity rotation (t = 0, c = 1, s = 0: every entry unchanged, exactly), and a lane whose
/// sweep rotated nothing is unchanged by later sweeps, so each lane's result depends on its own
/// matrix only: one matrix gives the same bits alone or among others. Every eigenvalue the reducer
/// and merge_cost use comes from here (not inlined: one compiled sequence of operations).
[[gnu::noinline]] void symmetric_eigenvalues_lanes(const Eigen::Matrix4d* const* M, std::size_t count, Eigen::Vector4d* out) {
  constexpr std::size_t L = Batch::size;
  constexpr int sym[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};
  alignas(64) double buffer[10][L];
  for (std::size_t l = 0; l < L; ++l) {
    const Eigen::Matrix4d& m = *M[l < count ? l : 0];  // unused lanes repeat the first matrix
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) buffer[sym[i][j]][l] = m(i, j);
  }
  Batch a[10];
  for (int e = 0; e < 10; ++e) a[e] = Batch::load_aligned(buffer[e]);
  constexpr double eps2 = 1e-32;
  // Each sweep visits the six pairs as three pairs of disjoint rotations, which do not depend on
  // each other: their divisions and square roots overlap.
  constexpr int order[6][2] = {{0, 1}, {2, 3}, {0, 2}, {1, 3}, {0, 3}, {1, 2}};
  const Batch zero(0.0), one(1.0);
  for (int sweep = 0; sweep < 20; ++sweep) {
    auto rotated = zero != zero;  // all false
    for (const auto& pq : order) {
      const int p = pq[0], q = pq[1];
      Batch& app = a[sym[p][p]];
      Batch& aqq = a[sym[q][q]];
      Batch& apq_ref = a[sym[p][q]];
      const Batch apq = apq_ref;
      const auto skip = (apq == zero) | (apq * apq <= eps2 * xsimd::abs(app * aqq));
      if (xsimd::all(skip)) continue;
      rotated = rotated | !skip;
      const Batch theta = (aqq - app) / (2.0 * apq);
      const Batch t_raw = xsimd::select(theta >= zero, one, -one) / (xsimd::abs(theta) + xsimd::sqrt(theta * theta + 1.0));
      const Batch t = xsimd::select(skip, zero, t_raw);
      const Batch c_raw = 1.0 / xsimd::sqrt(t * t + 1.0);
      const Batch c = xsimd::select(skip, one, c_raw), s = xsimd::select(skip, zero, t * c_raw);
      app = app - t * apq;
      aqq = aqq + t * apq;
      apq_ref = xsimd::select(skip, apq, zero);
      for (int r = 0; r < 4; ++r) {
        if (r == p || r == q) continue;
        Batch& arp = a[sym[r][p]];
        Batch& arq = a[sym[r][q]];
        const Batch x = arp, y = arq;
        arp = c * x - s * y;
        arq = s * x + c * y;
      }
    }
    if (!xsimd::any(rotated)) break;
  }
  alignas(64) double diag[4][L];
  for (int i = 0; i < 4; ++i) a[sym[i][i]].store_aligned(diag[i]);
  for (std::size_t l = 0; l < count; ++l) {
    Eigen::Vector4d e(diag[0][l], diag[1][l], diag[2][l], diag[3][l]);
    std::sort(e.data(), e.data() + 4);
    out[l] = e;
  }
}

/// The eigenvalues of one matrix (the same kernel and bits as among others).
Eigen::Vector4d symmetric_eigenvalues(const Eigen::Matrix4d& M) {
  const Eigen::Matrix4d* p = &M;
  Eigen::Vector4d e;
  symmetric_eigenvalues_lanes(&p, 1, &e);
  return e;
}

struct PairCost {
  double cost = 0;
  bool clamped = false;  // the fit ended at min_kappa: Gibbs' bound phi >= G may be loose
};

/// Runnalls' cost (eq. 14) from the components' scatters and entropies:
///   w_a (phi - H_a) + w_b (phi - H_b),  phi = log F(K_ab) - sum_k k_ab,k m_ab,k,
/// K_ab the concentrations fitted to the eigenvalues m_ab of the merged scatter. Written as two
/// weighted differences rather than (w_a + w_b) phi - w_a H_a - w_b H_b so that a component of tiny
/// weight contributes a tiny cost instead of the rounding error of a large difference.
PairCost pair_cost_from_eigenvalues(double w_a, double H_a, double w_b, double H_b, Eigen::Vector4d m,
                                    const FitOptions& fit) {
  if (!(w_a + w_b > 0)) return {};  // two zero weights: nothing to lose (zero weights are removed first)
  // The same eigenvalue normalization as fit_bingham: clamp rounding negatives, unit sum.
  m = m.cwiseMax(0.0);
  m /= m.sum();
  const ConcentrationFit solved = fit_concentrations_with_log_normalizer(m.head<3>(), fit);
  const Eigen::Vector3d& k = solved.kappa;
  const double phi = solved.log_F - k.dot(m.head<3>());
  const double cost = w_a * (phi - H_a) + w_b * (phi - H_b);
  return {cost > 0 ? cost : 0.0, k.minCoeff() <= fit.min_kappa};  // KL >= 0: a negative value is rounding
}

PairCost pair_cost_detail(double w_a, const Eigen::Matrix4d& S_a, double H_a, double w_b, const Eigen::Matrix4d& S_b,
                          double H_b, const FitOptions& fit) {
  if (!(w_a + w_b > 0)) return {};
  return pair_cost_from_eigenvalues(w_a, H_a, w_b, H_b, symmetric_eigenvalues(merged_scatter(w_a, S_a, w_b, S_b)), fit);
}

double pair_cost(double w_a, const Eigen::Matrix4d& S_a, double H_a, double w_b, const Eigen::Matrix4d& S_b,
                 double H_b, const FitOptions& fit) {
  return pair_cost_detail(w_a, S_a, H_a, w_b, S_b, H_b, fit).cost;
}

/// One side of a pair, as the bounds need it.
struct ComponentView {
  double w;
  const Eigen::Matrix4d& S;  // scatter
  const Eigen::Matrix4d& A;  // parameter matrix
  const Eigen::Vector4d& mode;
  double log_F;
};

/// The curvature lower bound of the header, W pi (1 - pi) |D|^4 / (2 tr(N^T N S(tbar))), with
/// E = D, u near the top eigenvector of S(tbar) (one power step from the heavier mode; any unit u is
/// valid), c = u^T D u and N = (D - c I) + u (Mu)^T - (Mu) u^T (so N u = 0 and x^T N x = x^T D x - c);
/// 0 where it is not a positive finite number. One component against Batch::size partners at once
/// (structure of arrays, one register per field: ~40 ns per pair as 4 x 4 matrix code, a few ns per
/// pair like this). Per slot the fields are: the weight, the ten entries of the scatter S
/// (00 01 02 03 11 12 13 22 23 33) and the mode.
constexpr int kCurvatureFields = 15;

inline Batch curvature_lanes(const Batch (&i)[kCurvatureFields], const Batch (&j)[kCurvatureFields]) {
  // Symmetric 4 x 4 entry (r, c) from the ten stored ones.
  constexpr int sym[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};
  const Batch wi = i[0], wj = j[0];
  const Batch W = wi + wj;
  const Batch pi = wi / W;
  const Batch pq = (wi / W) * (wj / W);
  Batch D[10], Sb[10];
  const Batch tbar = (1.0 + pi) / 3.0;
  for (int e = 0; e < 10; ++e) {
    D[e] = i[1 + e] - j[1 + e];
    Sb[e] = (1.0 - tbar) * j[1 + e] + tbar * i[1 + e];
  }
  const Batch d2 = D[0] * D[0] + D[4] * D[4] + D[7] * D[7] + D[9] * D[9] +
                   2.0 * (D[1] * D[1] + D[2] * D[2] + D[3] * D[3] + D[5] * D[5] + D[6] * D[6] + D[8] * D[8]);
  const auto heavier_i = wi >= wj;
  Batch u[4];
  for (int r = 0; r < 4; ++r) u[r] = xsimd::select(heavier_i, i[11 + r], j[11 + r]);
  {  // one power step
    Batch v[4];
    for (int r = 0; r < 4; ++r) v[r] = Sb[sym[r][0]] * u[0] + Sb[sym[r][1]] * u[1] + Sb[sym[r][2]] * u[2] + Sb[sym[r][3]] * u[3];
    const Batch norm = xsimd::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    const auto ok = norm > 0.0;
    for (int r = 0; r < 4; ++r) u[r] = xsimd::select(ok, v[r] / norm, u[r]);
  }
  Batch Du[4];
  for (int r = 0; r < 4; ++r) Du[r] = D[sym[r][0]] * u[0] + D[sym[r][1]] * u[1] + D[sym[r][2]] * u[2] + D[sym[r][3]] * u[3];
  const Batch c = u[0] * Du[0] + u[1] * Du[1] + u[2] * Du[2] + u[3] * Du[3];
  Batch Mu[4];
  for (int r = 0; r < 4; ++r) Mu[r] = Du[r] - c * u[r];
  Batch N[4][4];
  for (int r = 0; r < 4; ++r)
    for (int q = 0; q < 4; ++q) N[r][q] = D[sym[r][q]] + u[r] * Mu[q] - Mu[r] * u[q] - (r == q ? c : Batch(0.0));
  Batch v(0.0);  // tr(N S N^T) = sum_rq (N S)_rq N_rq
  for (int r = 0; r < 4; ++r)
    for (int q = 0; q < 4; ++q)
      v += (N[r][0] * Sb[sym[0][q]] + N[r][1] * Sb[sym[1][q]] + N[r][2] * Sb[sym[2][q]] + N[r][3] * Sb[sym[3][q]]) * N[r][q];
  const Batch bound = W * pq * 0.5 * d2 * d2 / v;
  const auto valid = (W > 0.0) & (d2 > 0.0) & (v > 0.0) & (bound >= 0.0) & (bound < std::numeric_limits<double>::infinity());
  return xsimd::select(valid, bound, Batch(0.0));
}

/// curvature_lanes of component `a` (fields at stride `a_stride`) against `count` partners whose
/// fields are contiguous (field f of partner k at partners[f * stride + k]); the bounds into out[k].
/// The tail goes through a padded copy (lanes past the end repeat partner 0), so every partner
/// takes the same instructions.
void curvature_bounds(const double* a, std::size_t a_stride, const double* partners, std::size_t stride, std::size_t count,
                      double* out) {
  constexpr std::size_t L = Batch::size;
  Batch fa[kCurvatureFields], fb[kCurvatureFields];
  for (int f = 0; f < kCurvatureFields; ++f) fa[f] = Batch(a[f * a_stride]);
  std::size_t k = 0;
  for (; k + L <= count; k += L) {
    for (int f = 0; f < kCurvatureFields; ++f) fb[f] = Batch::load_unaligned(partners + f * stride + k);
    curvature_lanes(fa, fb).store_unaligned(out + k);
  }
  if (k == count) return;
  alignas(64) double buffer[L];
  for (int f = 0; f < kCurvatureFields; ++f) {
    for (std::size_t l = 0; l < L; ++l) buffer[l] = partners[f * stride + (k + l < count ? k + l : 0)];
    fb[f] = Batch::load_aligned(buffer);
  }
  curvature_lanes(fa, fb).store_aligned(buffer);
  for (std::size_t l = 0; k + l < count; ++l) out[k + l] = buffer[l];
}

/// The fields of curvature_lanes for one component.
void curvature_fields(double w, const Eigen::Matrix4d& S, const Eigen::Vector4d& mode, double* f, std::size_t stride) {
  const double v[kCurvatureFields] = {w,       S(0, 0), S(0, 1), S(0, 2), S(0, 3), S(1, 1), S(1, 2), S(1, 3),
                                      S(2, 2), S(2, 3), S(3, 3), mode[0], mode[1], mode[2], mode[3]};
  for (int k = 0; k < kCurvatureFields; ++k) f[k * stride] = v[k];
}

/// The Jensen-Shannon lower bound of the header: W [h(pi) - 2 ln 2 sqrt(pi (1 - pi)) BC].
/// e: the eigenvalues of (A_i + A_j) / 2, ascending.
double jensen_shannon_from_eigenvalues(const ComponentView& i, const ComponentView& j, const Eigen::Vector4d& e) {
  const double W = i.w + j.w;
  if (!(W > 0)) return 0;
  const double p = i.w / W, q = j.w / W;
  const double h = (p > 0 ? -p * std::log(p) : 0.0) + (q > 0 ? -q * std::log(q) : 0.0);
  Eigen::Vector3d k = e.head<3>().array() - e[3];
  // Clamping up only raises F, hence BC: the bound stays valid.
  for (int r = 0; r < 3; ++r) k[r] = std::clamp(k[r], kMinConcentration, 0.0);
  const double log_bc = e[3] + log_normalizer(k) - 0.5 * (i.log_F + j.log_F);
  const double bc = std::min(1.0, std::exp(log_bc));
  const double bound = W * (h - 2 * std::numbers::ln2 * std::sqrt(p * q) * bc);
  return std::isfinite(bound) ? bound : 0.0;
}

double jensen_shannon_bound(const ComponentView& i, const ComponentView& j) {
  return jensen_shannon_from_eigenvalues(i, j, symmetric_eigenvalues(0.5 * (i.A + j.A)));
}

void check_merge_weights(double w_i, double w_j) {
  for (const double w : {w_i, w_j})
    if (!(std::isfinite(w) && w >= 0))
      throw std::invalid_argument("merge: weight " + format_number(w) + " must be finite and >= 0");
  if (!(w_i + w_j > 0)) throw std::invalid_argument("merge: the two weights sum to zero; expected a positive sum");
}

void throw_if_invalid(const std::string& error) {
  if (!error.empty()) throw std::invalid_argument(error);
}

/// Every input component kept, in order: the "nothing to do" result (a plain copy, bit for bit;
/// it reuses out's storage once that has held as many components).
void unchanged(const BinghamMixture& mixture, std::span<std::uint32_t> assignment, BinghamMixture& out) {
  std::iota(assignment.begin(), assignment.end(), std::uint32_t{0});
  out = mixture;
}

}  // namespace

// --- The interface ---------------------------------------------------------------------------------

void MixtureReducer::reduce(const BinghamMixture& mixture, std::size_t n_max, BinghamMixture& out) {
  if (&out == &mixture)
    throw std::invalid_argument(std::string(name()) + " reduce: the output mixture is the input; expected a different object");
  if (mixture.empty()) throw std::invalid_argument(std::string(name()) + " reduce: the mixture has no components");
  if (n_max == 0) throw std::invalid_argument(std::string(name()) + " reduce: n_max = 0; expected at least 1 component");
  if (mixture.size() >= kRemoved)
    throw std::invalid_argument(std::string(name()) + " reduce: " + std::to_string(mixture.size()) +
                                " components; at most 2^32 - 2 are supported");
  summary_ = ReductionSummary{};
  summary_.reducer = name();
  summary_.input_components = mixture.size();
  assignment_.assign(mixture.size(), kRemoved);
  reduce_components(mixture, n_max, summary_, assignment_, out);
  summary_.output_components = out.size();
}

BinghamMixture MixtureReducer::reduce(const BinghamMixture& mixture, std::size_t n_max) {
  BinghamMixture out;
  reduce(mixture, n_max, out);
  return out;
}

void MixtureReducer::reserve(std::size_t max_components) { assignment_.reserve(max_components); }

// --- Runnalls --------------------------------------------------------------------------------------

Bingham merge_components(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j, const FitOptions& fit) {
  check_merge_weights(w_i, w_j);
  throw_if_invalid(fit.validate());
  return fit_bingham(merged_scatter(w_i, b_i.scatter(), w_j, b_j.scatter()), fit);
}

double merge_cost(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j, const FitOptions& fit) {
  check_merge_weights(w_i, w_j);
  throw_if_invalid(fit.validate());
  return pair_cost(w_i, b_i.scatter(), b_i.entropy(), w_j, b_j.scatter(), b_j.entropy(), fit);
}

namespace detail {
// For the tests (declared there): the bounds of the header on two weighted Binghams.
double runnalls_curvature_bound(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j) {
  double f_i[kCurvatureFields], f_j[kCurvatureFields], bound = 0;
  curvature_fields(w_i, b_i.scatter(), b_i.mode(), f_i, 1);
  curvature_fields(w_j, b_j.scatter(), b_j.mode(), f_j, 1);
  curvature_bounds(f_i, 1, f_j, 1, 1, &bound);  // the reducer's own kernel
  return bound;
}
double runnalls_jensen_shannon_bound(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j) {
  const Eigen::Matrix4d S_i = b_i.scatter(), S_j = b_j.scatter(), A_i = b_i.parameter_matrix(), A_j = b_j.parameter_matrix();
  const Eigen::Vector4d u_i = b_i.mode(), u_j = b_j.mode();
  return jensen_shannon_bound({w_i, S_i, A_i, u_i, b_i.log_normalizer()}, {w_j, S_j, A_j, u_j, b_j.log_normalizer()});
}
Eigen::Vector4d symmetric_eigenvalues_4x4(const Eigen::Matrix4d& M) { return symmetric_eigenvalues(M); }
}  // namespace detail

std::string RunnallsOptions::validate() const {
  if (!(std::isfinite(negligible_weight) && negligible_weight >= 0 && negligible_weight < 1))
    return "RunnallsOptions.negligible_weight = " + format_number(negligible_weight) + " must be in [0, 1)";
  if (const std::string e = fit.validate(); !e.empty()) return "RunnallsOptions.fit: " + e;
  if (grain_size < 1) return "RunnallsOptions.grain_size must be >= 1 (got 0)";
  return {};
}

/// Per slot (the participating input components in input order; a merge keeps the lower slot of the
/// pair): the current weight, scatter, parameter matrix, mode, log F, entropy, |k1| and Bingham.
/// Per pair: the key (a lower bound, or the exact cost) in a full symmetric n x n table (rows are
/// scanned; dead slots and the diagonal hold +inf), and, at s * n + t for s < t, the key's level and
/// the lower bound the merge rule may use. Each row keeps its least partner in the full greedy's
/// order (key, lower slot, higher slot), so the least key overall is a scan of n row minima. When
/// half of the slots are dead, the live ones are renumbered in order and n shrinks (compact).
struct RunnallsReducer::Workspace {
  /// What a pair's key is: only the merge rule's bound (0), also its curvature bound (1), also its
  /// Jensen-Shannon bound (2), the exact cost (3).
  static constexpr std::uint8_t kExact = 3;
  /// Pairs refined together.
  static constexpr std::size_t kBatch = 16;
  /// Tables of at least this many slots are compacted when half of their slots have died.
  static constexpr std::size_t kCompactFrom = 64;
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  std::size_t n = 0;
  std::vector<double> weight, entropy, log_F, kmax;
  std::vector<Eigen::Matrix4d> scatter, parameter;
  std::vector<Eigen::Vector4d> mode;
  std::vector<Bingham> component;
  std::vector<std::uint32_t> live;  // live slots, ascending
  std::vector<double> key;          // full table
  std::vector<double> lower;        // upper triangle
  std::vector<std::uint8_t> level;  // upper triangle
  std::vector<std::uint32_t> best;  // per row: the least partner
  struct Job {
    std::uint32_t a, b;
    std::uint32_t exact = 0, bounds = 0;  // evaluations done
  };
  struct Candidate {
    double key;
    std::uint32_t a, b;
  };
  std::vector<Job> batch;
  // One refinement round's work (at most kBatch pairs): batch indices still to refine, and the
  // Jensen-Shannon and exact-cost jobs of one level with their matrices and eigenvalues.
  std::array<std::uint32_t, kBatch> pending, js_job, exact_job;
  std::array<Eigen::Matrix4d, kBatch> js_matrix, exact_matrix;
  // Both kinds' eigenvalue problems of a level go through the SIMD lanes together (fewer
  // half-empty calls): the Jensen-Shannon ones first, then the exact ones.
  std::array<const Eigen::Matrix4d*, 2 * kBatch> level_matrix;
  std::array<Eigen::Vector4d, 2 * kBatch> level_eigen;
  std::array<PairCost, kBatch> exact_result;
  std::array<Candidate, kBatch + 1> top;  // the least row minima of a round, sorted
  std::vector<double> fresh;
  std::vector<std::uint32_t> scratch, new_index;
  std::vector<double> out_weights;
  std::vector<Bingham> out_components;
  /// Per slot the curvature bound's fields (field f of slot s at f * n + s), and a merged
  /// component's bounds against every slot.
  std::vector<double> fields, packed_bound;
  /// The live slots' fields compacted (position p at f * n + p; slot live_slot[p], position
  /// position_of[s]), so that a merged component's bounds are computed against the live slots
  /// only (a dead slot leaves by a swap with the last position; each lane's bound depends on its
  /// own pair only, so positions do not change the bits).
  std::vector<double> live_fields;
  std::vector<std::uint32_t> live_slot, position_of;
  std::size_t n_live_fields = 0;

  void copy_fields(std::uint32_t s, std::size_t p) {
    for (int f = 0; f < kCurvatureFields; ++f) live_fields[f * n + p] = fields[f * n + s];
  }
  /// Renumbers the live slots 0 .. L - 1 in their order (so the tie order (key, lower slot,
  /// higher slot) is unchanged) and shrinks every table to L x L: the tables are what the
  /// bookkeeping's time goes into (cache misses), and after L <= n / 2 merges most of an n x n
  /// table is dead. Values are copied, not recomputed: the same bits. `assignment` holds live slots.
  void compact(std::span<std::uint32_t> assignment) {
    const std::size_t L = live.size();
    new_index.resize(n);
    for (std::uint32_t r = 0; r < L; ++r) new_index[live[r]] = r;
    // In place, forwards: every destination index is <= its source (live is ascending, L <= n),
    // and every later source is beyond it.
    for (std::uint32_t r = 0; r < L; ++r) {
      const std::uint32_t s = live[r];
      weight[r] = weight[s];
      entropy[r] = entropy[s];
      log_F[r] = log_F[s];
      kmax[r] = kmax[s];
      scatter[r] = scatter[s];
      parameter[r] = parameter[s];
      mode[r] = mode[s];
      if (r != s) component[r] = component[s];
      row_key[r] = row_key[s];
      best[r] = new_index[best[s]];
    }
    for (int f = 0; f < kCurvatureFields; ++f)
      for (std::uint32_t r = 0; r < L; ++r) fields[f * L + r] = fields[f * n + live[r]];
    for (std::uint32_t r = 0; r < L; ++r)
      for (std::uint32_t q = 0; q < L; ++q) {
        const std::size_t from = static_cast<std::size_t>(live[r]) * n + live[q], to = static_cast<std::size_t>(r) * L + q;
        key[to] = key[from];
        lower[to] = lower[from];
        level[to] = level[from];
      }
    for (std::uint32_t& slot : assignment)
      if (slot != MixtureReducer::kRemoved) slot = new_index[slot];
    n = L;
    for (std::uint32_t r = 0; r < L; ++r) live[r] = r;
    blocks = (n + kBlock - 1) / kBlock;
    for (std::uint32_t r = 0; r < L; ++r) rebuild_blocks(r);  // exact minima: best and row_key stay right
    init_live_fields();
  }
  void init_live_fields() {
    live_fields.resize(kCurvatureFields * n);
    live_slot.resize(n);
    position_of.resize(n);
    n_live_fields = 0;
    for (const std::uint32_t s : live) {
      live_slot[n_live_fields] = s;
      position_of[s] = static_cast<std::uint32_t>(n_live_fields);
      copy_fields(s, n_live_fields++);
    }
  }
  void remove_live_fields(std::uint32_t b) {
    const std::uint32_t p = position_of[b], last_slot = live_slot[--n_live_fields];
    copy_fields(last_slot, p);
    live_slot[p] = last_slot;
    position_of[last_slot] = p;
  }

  std::size_t at(std::uint32_t s, std::uint32_t t) const {
    return s < t ? static_cast<std::size_t>(s) * n + t : static_cast<std::size_t>(t) * n + s;
  }
  double& full(std::uint32_t s, std::uint32_t t) { return key[static_cast<std::size_t>(s) * n + t]; }
  static bool before(const Candidate& x, const Candidate& y) {
    if (x.key != y.key) return x.key < y.key;
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  }
  Candidate row_min(std::uint32_t s) const {
    const std::uint32_t t = best[s];
    return {key[static_cast<std::size_t>(s) * n + t], std::min(s, t), std::max(s, t)};
  }
  /// Row s's entries [kBlock j, kBlock (j + 1)) have a lower bound on their least key in
  /// block_min[s * blocks + j] (exact after rebuild_blocks; a key that goes down lowers it; one that
  /// goes up leaves it, stale but still a bound, until a rescan looks at that block), so that
  /// finding a row's least partner reads `blocks` minima and about one block instead of the n keys
  /// (a plain row scan was ~17% of the reducer's time: ~12k per reduction of 280, one per refined
  /// pair and side; blocks of 16 measured slower, of 64 the same).
  static constexpr std::size_t kBlock = 32;
  std::size_t blocks = 0;
  std::vector<double> block_min;
  /// Per row: the key of its least partner, key(s, best[s]), contiguous so that a round's
  /// selection reads n doubles instead of n scattered table entries.
  std::vector<double> row_key;

  /// The least key of row s's block j (the keys are never NaN).
  double scan_block(std::uint32_t s, std::size_t j) const {
    const double* row = key.data() + static_cast<std::size_t>(s) * n;
    const std::size_t end = std::min(n, (j + 1) * kBlock);
    std::size_t t = j * kBlock;
    double low = kInf;
    constexpr std::size_t L = Batch::size;
    if (L <= kBlock && end - t == kBlock) {
      Batch m(kInf);
      for (; t < end; t += L) m = xsimd::min(m, Batch::load_unaligned(row + t));
      alignas(64) double lanes[L];
      m.store_aligned(lanes);
      for (std::size_t l = 0; l < L; ++l) low = std::min(low, lanes[l]);
      return low;
    }
    for (; t < end; ++t) low = std::min(low, row[t]);
    return low;
  }
  void rebuild_blocks(std::uint32_t s) {
    for (std::size_t j = 0; j < blocks; ++j) block_min[s * blocks + j] = scan_block(s, j);
  }
  /// Entry (s, t) is now `now` (already written): keeps block_min a lower bound.
  void block_changed(std::uint32_t s, std::uint32_t t, double now) {
    double& m = block_min[s * blocks + t / kBlock];
    if (now < m) m = now;
  }
  /// The least partner of s: the least key, and among equal keys the lowest t (which is also the
  /// least pair (min, max) of the row); s itself when every key is +inf. The block of least
  /// (bound, index) is scanned; if its bound was stale it is corrected and the search repeats.
  /// Once it is exact, every other block's keys are >= their bounds >= this one, and an earlier
  /// block of equal bound would have been chosen first: it holds the least key, lowest t first.
  void rescan(std::uint32_t s) {
    double* m = block_min.data() + s * blocks;
    std::size_t j_best = 0;
    double low = 0;
    for (;;) {
      j_best = 0;
      low = m[0];
      for (std::size_t j = 1; j < blocks; ++j)
        if (m[j] < low) low = m[j], j_best = j;  // strictly less: the lowest block among equal bounds
      if (!(low < kInf)) break;  // every bound +inf: every key +inf
      const double exact = scan_block(s, j_best);
      if (exact == low) break;
      m[j_best] = exact;
    }
    std::uint32_t arg = s;
    if (low < kInf) {
      const double* row = key.data() + static_cast<std::size_t>(s) * n;
      std::size_t t = j_best * kBlock;
      while (row[t] != low) ++t;  // the block holds its minimum
      arg = static_cast<std::uint32_t>(t);
    }
    best[s] = arg;
    row_key[s] = low;
  }
  /// Pair (s, t)'s key changed (both table entries already set): keeps best[s] and row_key[s] right.
  void changed(std::uint32_t s, std::uint32_t t) {
    if (best[s] == t) {
      rescan(s);
    } else {
      const Candidate now = row_min(s), with_t{full(s, t), std::min(s, t), std::max(s, t)};
      if (before(with_t, now)) best[s] = t;
      row_key[s] = full(s, best[s]);
    }
  }
  void set_key(std::uint32_t s, std::uint32_t t, double k) {
    full(s, t) = full(t, s) = k;
    block_changed(s, t, k);
    block_changed(t, s, k);
  }
  /// Slot b is dead: its row and column become +inf.
  void kill(std::uint32_t b) {
    for (std::uint32_t t = 0; t < n; ++t) full(t, b) = full(b, t) = kInf;  // the bounds stay valid
    for (std::size_t j = 0; j < blocks; ++j) block_min[b * blocks + j] = kInf;
    row_key[b] = kInf;
  }

  ComponentView view(std::uint32_t s) const { return {weight[s], scatter[s], parameter[s], mode[s], log_F[s]}; }
  /// What the bounds of pair (s, t) are lowered by (see the header).
  double margin(std::uint32_t s, std::uint32_t t) const {
    return (weight[s] + weight[t]) *
           (1e-8 * (1 + std::abs(entropy[s]) + std::abs(entropy[t])) + 1e-13 * (kmax[s] + kmax[t]));
  }
  void set_slot(std::uint32_t s, double w, const Bingham& b) {
    weight[s] = w;
    component[s] = b;
    scatter[s] = b.scatter();
    parameter[s] = b.parameter_matrix();
    mode[s] = b.mode();
    log_F[s] = b.log_normalizer();
    entropy[s] = b.entropy();
    kmax[s] = -b.kappa()[0];
    curvature_fields(w, scatter[s], mode[s], fields.data() + s, n);
  }
  /// The curvature bound of pair (s, t), before the margin.
  double curvature(std::uint32_t s, std::uint32_t t) const {
    double bound = 0;
    curvature_bounds(fields.data() + s, n, fields.data() + t, n, 1, &bound);
    return bound;
  }
  void reserve(std::size_t m) {
    for (auto* v : {&weight, &entropy, &log_F, &kmax, &out_weights, &fresh, &packed_bound}) v->reserve(m);
    fields.reserve(kCurvatureFields * m);
    live_fields.reserve(kCurvatureFields * m);
    live_slot.reserve(m);
    position_of.reserve(m);
    scatter.reserve(m);
    parameter.reserve(m);
    mode.reserve(m);
    component.reserve(m);
    out_components.reserve(m);
    live.reserve(m);
    best.reserve(m);
    scratch.reserve(m);
    new_index.reserve(m);
    key.reserve(m * m);
    block_min.reserve(m * ((m + kBlock - 1) / kBlock));
    row_key.reserve(m);
    lower.reserve(m * m);
    level.reserve(m * m);
    batch.reserve(kBatch);
  }
};

RunnallsReducer::RunnallsReducer(const RunnallsOptions& options)
    : options_(options), work_(std::make_unique<Workspace>()) {
  throw_if_invalid(options_.validate());
}
RunnallsReducer::~RunnallsReducer() = default;
RunnallsReducer::RunnallsReducer(RunnallsReducer&&) noexcept = default;
RunnallsReducer& RunnallsReducer::operator=(RunnallsReducer&&) noexcept = default;

void RunnallsReducer::reserve(std::size_t max_components) {
  MixtureReducer::reserve(max_components);
  work_->reserve(max_components);
}

void RunnallsReducer::reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary& summary,
                                        std::span<std::uint32_t> assignment, BinghamMixture& out) {
  if (mixture.size() <= n_max) return unchanged(mixture, assignment, out);
  Workspace& w = *work_;

  // The inputs that take part (ascending): weight > 0 (a zero weight is removed exactly, without a
  // merge), then the negligible ones removed, lightest first (ties: the later input first), while
  // more than n_max remain. assignment[l] = 0 marks a participant until slots are numbered.
  std::vector<std::uint32_t>& inputs = w.live;
  inputs.clear();
  for (std::uint32_t l = 0; l < mixture.size(); ++l) {
    if (mixture.weight(l) > 0) {
      inputs.push_back(l);
      assignment[l] = 0;
    } else {
      ++summary.removed;
    }
  }
  if (inputs.size() > n_max && options_.negligible_weight > 0) {
    const double floor = options_.negligible_weight * *std::max_element(mixture.weights().begin(), mixture.weights().end());
    std::vector<std::uint32_t>& light = w.scratch;
    light.clear();
    for (const std::uint32_t l : inputs)
      if (mixture.weight(l) < floor) light.push_back(l);
    std::sort(light.begin(), light.end(), [&](std::uint32_t a, std::uint32_t b) {
      return mixture.weight(a) != mixture.weight(b) ? mixture.weight(a) < mixture.weight(b) : a > b;
    });
    const std::size_t drop = std::min(light.size(), inputs.size() - n_max);
    for (std::size_t r = 0; r < drop; ++r) {
      assignment[light[r]] = kRemoved;
      summary.removed_weight += mixture.weight(light[r]);
    }
    summary.removed += drop;
    std::erase_if(inputs, [&](std::uint32_t l) { return assignment[l] == kRemoved; });
  }

  // Slots 0 .. n - 1 hold the participants in input order.
  std::size_t n = inputs.size();  // the table size; shrinks when the tables are compacted
  w.reserve(n);
  w.n = n;
  for (auto* v : {&w.weight, &w.entropy, &w.log_F, &w.kmax}) v->resize(n);
  w.fields.resize(kCurvatureFields * n);
  w.scatter.resize(n);
  w.parameter.resize(n);
  w.mode.resize(n);
  w.component.resize(n);
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t l = inputs[s];
    w.set_slot(s, mixture.weight(l), mixture.component(l));
    assignment[l] = s;  // a slot, mapped to an output index at the end
  }
  std::iota(w.live.begin(), w.live.end(), std::uint32_t{0});  // w.live is `inputs`: n entries

  const FitOptions& fit = options_.fit;
  if (w.live.size() > n_max) {
    // The curvature bound of every pair, once (TBB-parallel over rows; each entry alone, so the
    // table does not depend on the thread count), then each row's least partner.
    w.key.resize(n * n);
    w.lower.resize(n * n);
    w.level.assign(n * n, 1);
    w.best.resize(n);
    w.row_key.resize(n);
    w.blocks = (n + Workspace::kBlock - 1) / Workspace::kBlock;
    w.block_min.resize(n * w.blocks);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1), [&](const tbb::blocked_range<std::size_t>& rows) {
      for (std::size_t s = rows.begin(); s != rows.end(); ++s) {
        w.key[s * n + s] = Workspace::kInf;
        double* row = w.key.data() + s * n;
        curvature_bounds(w.fields.data() + s, n, w.fields.data() + s + 1, n, n - s - 1, row + s + 1);
        for (std::size_t t = s + 1; t < n; ++t) {
          const double bound = std::max(0.0, row[t] - w.margin(static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(t)));
          row[t] = w.key[t * n + s] = w.lower[s * n + t] = bound;
        }
      }
    });
    summary.bound_evaluations += n * (n - 1) / 2;
    w.init_live_fields();
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, static_cast<std::uint32_t>(n), 16),
                      [&](const tbb::blocked_range<std::uint32_t>& rows) {
                        for (std::uint32_t s = rows.begin(); s != rows.end(); ++s) {
                          w.rebuild_blocks(s);
                          w.rescan(s);
                        }
                      });
  }

  while (w.live.size() > n_max) {
    if (w.live.size() * 2 <= n && n >= Workspace::kCompactFrom) {
      w.compact(assignment);
      n = w.n;
    }
    // The rows' least pairs in the full greedy's order (each pair once). If the first is an exact
    // cost it is no larger than any key, hence than any cost: the next merge. Otherwise refine the
    // bounds that come before the first exact cost (at most kBatch, in parallel) and look again.
    // One pass keeps the least kBatch + 1 row minima, sorted (insertion: most are rejected by one
    // comparison with the last kept), cut after the first exact cost (nothing behind it is needed).
    // Invariant: top[0, kept) is the sorted prefix of the minima seen so far, up to its first exact
    // cost (then last) and at most kBatch + 1 long.
    constexpr std::size_t cap = Workspace::kBatch + 1;
    std::size_t kept = 0;
    Workspace::Candidate* top = w.top.data();
    auto exact = [&](const Workspace::Candidate& c) { return w.level[w.at(c.a, c.b)] == Workspace::kExact; };
    // Rows are visited in slot order (dead slots have row_key +inf), Batch::size at a time: most
    // are behind the last kept candidate by key alone (one SIMD comparison; ties need the full
    // order, so they pass), and only those that pass are looked at one by one.
    double threshold_key = Workspace::kInf;  // keys above it cannot enter top
    bool last_exact = false;                 // top[kept - 1] is an exact cost
    bool closed = false;                     // kept == cap or last_exact: only what comes before top[kept - 1] enters
    auto visit = [&](std::uint32_t s) {
      const std::uint32_t t = w.best[s];
      const Workspace::Candidate c{w.row_key[s], std::min(s, t), std::max(s, t)};  // row_key[s] is key(s, t)
      const std::uint32_t other = c.a == s ? c.b : c.a;
      if (!(c.a == s || w.best[other] != s)) return;  // listed by its lower slot's row when both agree
      if (closed && !Workspace::before(c, top[kept - 1])) return;
      const bool full = kept == cap;
      std::size_t r = full ? kept - 1 : kept++;  // full: the last one goes
      for (; r > 0 && Workspace::before(c, top[r - 1]); --r) top[r] = top[r - 1];
      top[r] = c;
      // Only the last kept can be exact (top is cut after its first exact cost).
      if (exact(c)) kept = r + 1, last_exact = true;
      else if (full || r + 1 == kept) last_exact = false;  // a bound is now the last one
      closed = kept == cap || last_exact;
      if (closed) threshold_key = top[kept - 1].key;
    };
    {
      constexpr std::size_t L = Batch::size;
      const double* row_key = w.row_key.data();
      std::uint32_t s0 = 0;
      for (; s0 + L <= n; s0 += L) {
        const Batch k = Batch::load_unaligned(row_key + s0);
        if (!xsimd::any((k <= Batch(threshold_key)) & (k < Batch(Workspace::kInf)))) continue;
        for (std::uint32_t s = s0; s < s0 + L; ++s)
          if (row_key[s] <= threshold_key && row_key[s] < Workspace::kInf) visit(s);
      }
      for (std::uint32_t s = s0; s < n; ++s)
        if (row_key[s] <= threshold_key && row_key[s] < Workspace::kInf) visit(s);
    }
    w.batch.clear();
    std::size_t k_next = 0;  // the first candidate not refined: refining a pair past it is enough
    for (; k_next < kept && w.batch.size() < Workspace::kBatch; ++k_next) {
      const Workspace::Candidate& c = top[k_next];
      if (w.level[w.at(c.a, c.b)] == Workspace::kExact) break;
      w.batch.push_back({c.a, c.b, 0, 0});
    }
    const Workspace::Candidate threshold = k_next < kept ? top[k_next] : Workspace::Candidate{Workspace::kInf, 0, 0};
    if (!w.batch.empty()) {
      // Each pair refined until exact or behind `threshold` (then it would not come to the front
      // next), level by level over the batch, so that the eigenvalue problems of a level are solved
      // Batch::size at a time; the concentration fits of the exact costs are TBB-parallel (distinct
      // pairs: no races). Which pairs are refined, and how far, depends on the keys alone.
      constexpr std::size_t L = Batch::size;
      std::size_t pending = w.batch.size();
      for (std::size_t k = 0; k < pending; ++k) w.pending[k] = static_cast<std::uint32_t>(k);
      while (pending > 0) {
        std::size_t n_js = 0, n_exact = 0;
        for (std::size_t r = 0; r < pending; ++r) {
          const std::uint32_t k = w.pending[r];
          const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
          const std::size_t id = static_cast<std::size_t>(a) * n + b;
          if (w.level[id] == 0) {  // the curvature bound
            w.set_key(a, b, w.lower[id] = std::max(w.lower[id], w.curvature(a, b) - w.margin(a, b)));
            w.level[id] = 1;
            ++w.batch[k].bounds;
          } else if (w.level[id] == 1) {  // the Jensen-Shannon bound: eigenvalues of (A_a + A_b) / 2
            w.js_job[n_js] = k;
            w.js_matrix[n_js++] = 0.5 * (w.parameter[a] + w.parameter[b]);
          } else {  // the exact cost: eigenvalues of the merged scatter
            w.exact_job[n_exact] = k;
            w.exact_matrix[n_exact++] = merged_scatter(w.weight[a], w.scatter[a], w.weight[b], w.scatter[b]);
          }
        }
        for (std::size_t r = 0; r < n_js; ++r) w.level_matrix[r] = &w.js_matrix[r];
        for (std::size_t r = 0; r < n_exact; ++r) w.level_matrix[n_js + r] = &w.exact_matrix[r];
        for (std::size_t r = 0; r < n_js + n_exact; r += L)
          symmetric_eigenvalues_lanes(w.level_matrix.data() + r, std::min(L, n_js + n_exact - r), w.level_eigen.data() + r);
        const Eigen::Vector4d* js_eigen = w.level_eigen.data();
        const Eigen::Vector4d* exact_eigen = w.level_eigen.data() + n_js;
        for (std::size_t r = 0; r < n_js; ++r) {
          const std::uint32_t k = w.js_job[r];
          const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
          const std::size_t id = static_cast<std::size_t>(a) * n + b;
          const double bound = jensen_shannon_from_eigenvalues(w.view(a), w.view(b), js_eigen[r]) - w.margin(a, b);
          w.set_key(a, b, w.lower[id] = std::max(w.lower[id], bound));
          w.level[id] = 2;
          ++w.batch[k].bounds;
        }
        // The fits serially: a level has ~3 (at most kBatch) of ~0.6 us, and handing them to a
        // second thread measured slower on 2 cores (M+R step reduction 2.85 vs 2.64 ms).
        for (std::size_t r = 0; r < n_exact; ++r) {
          const std::uint32_t k = w.exact_job[r];
          const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
          w.exact_result[r] = pair_cost_from_eigenvalues(w.weight[a], w.entropy[a], w.weight[b], w.entropy[b], exact_eigen[r], fit);
        }
        for (std::size_t r = 0; r < n_exact; ++r) {  // the table (and its row minima) serially
          const std::uint32_t k = w.exact_job[r];
          const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
          const std::size_t id = static_cast<std::size_t>(a) * n + b;
          const PairCost& c = w.exact_result[r];
          if (!c.clamped) w.lower[id] = std::max(w.lower[id], c.cost - w.margin(a, b));
          w.set_key(a, b, c.cost);
          w.level[id] = Workspace::kExact;
          ++w.batch[k].exact;
        }
        std::size_t next = 0;
        for (std::size_t r = 0; r < pending; ++r) {
          const std::uint32_t k = w.pending[r];
          const std::uint32_t a = w.batch[k].a, b = w.batch[k].b;
          if (w.level[w.at(a, b)] != Workspace::kExact && !Workspace::before(threshold, {w.full(a, b), a, b})) w.pending[next++] = k;
        }
        pending = next;
      }
      for (const Workspace::Job& job : w.batch) {
        summary.cost_evaluations += job.exact;
        summary.bound_evaluations += job.bounds;
        w.changed(job.a, job.b);
        w.changed(job.b, job.a);
      }
      continue;
    }
    const std::uint32_t a = top[0].a, b = top[0].b;  // exact: the next merge
    const double c = top[0].key;

    // Merge b into a: the moment match, then the fitted Bingham's own scatter and entropy, so that
    // later costs are exact KL sums for the component the mixture actually holds.
    const Bingham merged = fit_bingham(merged_scatter(w.weight[a], w.scatter[a], w.weight[b], w.scatter[b]), fit);
    const double w_ab = w.weight[a] + w.weight[b];
    w.live.erase(std::find(w.live.begin(), w.live.end(), b));
    for (std::uint32_t& slot : assignment)
      if (slot == b) slot = a;
    ++summary.merges;
    summary.total_cost += c;
    summary.final_cost = c;
    const std::size_t L = w.live.size();
    if (L <= n_max) {  // no costs needed after the last merge
      w.set_slot(a, w_ab, merged);
      w.weight[b] = 0;
      break;
    }

    // cost(a', t) >= max(cost(a, t), cost(b, t)) - c from the old a's and b's lower bounds, lowered
    // by the margin.
    w.fresh.resize(L);
    for (std::size_t k = 0; k < L; ++k) {
      const std::uint32_t t = w.live[k];
      w.fresh[k] = t == a ? 0.0 : std::max(w.lower[w.at(a, t)], w.lower[w.at(b, t)]) - c;
    }
    w.set_slot(a, w_ab, merged);
    w.weight[b] = 0;
    w.kill(b);
    w.remove_live_fields(b);
    w.copy_fields(a, w.position_of[a]);
    // With the new pair's curvature bound (a few ns each in SIMD; computed now rather than when the
    // pair comes to the front: refining one at a time costs two row scans per pair), against every
    // live slot (compacted fields; a's bound against itself is not used).
    const std::size_t n_lf = w.n_live_fields;
    w.packed_bound.resize(n);
    if (n_lf <= options_.grain_size) {
      curvature_bounds(w.fields.data() + a, n, w.live_fields.data(), n, n_lf, w.packed_bound.data());
    } else {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n_lf, options_.grain_size), [&](const tbb::blocked_range<std::size_t>& r) {
        curvature_bounds(w.fields.data() + a, n, w.live_fields.data() + r.begin(), n, r.size(), w.packed_bound.data() + r.begin());
      });
    }
    for (std::size_t k = 0; k < L; ++k) {
      const std::uint32_t t = w.live[k];
      if (t == a) continue;
      const std::size_t id = w.at(a, t);
      const double m = w.margin(a, t);
      const double bound = std::max({0.0, w.fresh[k] - m, w.packed_bound[w.position_of[t]] - m});
      w.lower[id] = bound;
      w.level[id] = 1;
      w.full(t, a) = w.full(a, t) = bound;
      w.block_changed(t, a, bound);
    }
    w.rebuild_blocks(a);  // row a is new throughout
    summary.bound_evaluations += L - 1;
    for (const std::uint32_t t : w.live) {
      if (t == a) continue;
      if (w.best[t] == a || w.best[t] == b) {
        w.rescan(t);  // its partner changed or vanished
      } else {  // its least partner's key is as it was (row_key[t]): only (t, a) can overtake it
        const double k = w.full(t, a);
        if (k < w.row_key[t] || (k == w.row_key[t] && a < w.best[t])) w.best[t] = a, w.row_key[t] = k;
      }
    }
    w.rescan(a);
  }

  // Live slots in ascending order become the output; assignment maps slots to output indices.
  w.out_weights.clear();
  w.out_components.clear();
  std::vector<std::uint32_t>& index_of_slot = w.scratch;
  index_of_slot.resize(n);
  for (const std::uint32_t s : w.live) {
    index_of_slot[s] = static_cast<std::uint32_t>(w.out_weights.size());
    w.out_weights.push_back(w.weight[s]);
    w.out_components.push_back(w.component[s]);
  }
  for (std::uint32_t& slot : assignment)
    if (slot != kRemoved) slot = index_of_slot[slot];
  out.assign_unnormalized(w.out_weights, w.out_components);
}

// --- Pruning ---------------------------------------------------------------------------------------

std::string PruningOptions::validate() const {
  if (!(std::isfinite(min_weight) && min_weight >= 0 && min_weight < 1))
    return "PruningOptions.min_weight = " + format_number(min_weight) + " must be in [0, 1)";
  return {};
}

PruningReducer::PruningReducer(const PruningOptions& options) : options_(options) {
  throw_if_invalid(options_.validate());
}

void PruningReducer::reserve(std::size_t max_components) {
  MixtureReducer::reserve(max_components);
  order_.reserve(max_components);
  weights_.reserve(max_components);
  components_.reserve(max_components);
}

void PruningReducer::reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary& summary,
                                       std::span<std::uint32_t> assignment, BinghamMixture& out) {
  const std::size_t n = mixture.size();
  if (n <= n_max && options_.min_weight == 0) return unchanged(mixture, assignment, out);
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), std::uint32_t{0});
  // Heaviest first; equal weights keep their input order, so the result is reproducible.
  // (std::stable_sort may allocate a buffer; a sort on (weight, index) does not.)
  std::sort(order_.begin(), order_.end(), [&](std::uint32_t i, std::uint32_t j) {
    return mixture.weight(i) != mixture.weight(j) ? mixture.weight(i) > mixture.weight(j) : i < j;
  });
  std::size_t keep = std::min(n, n_max);
  while (keep > 1 && !(mixture.weight(order_[keep - 1]) > 0 && mixture.weight(order_[keep - 1]) >= options_.min_weight))
    --keep;  // zero weights and those below min_weight go; the heaviest stays
  for (std::size_t r = 0; r < keep; ++r) assignment[order_[r]] = 0;  // marked; numbered below
  weights_.clear();
  components_.clear();
  for (std::size_t l = 0; l < n; ++l) {  // the kept components in input order
    if (assignment[l] == kRemoved) {
      summary.removed_weight += mixture.weight(l);
      continue;
    }
    assignment[l] = static_cast<std::uint32_t>(weights_.size());
    weights_.push_back(mixture.weight(l));
    components_.push_back(mixture.component(l));
  }
  summary.removed = n - keep;
  // KL(output || input) <= -log(kept weight); log1p keeps it accurate when little is dropped.
  summary.total_cost = summary.final_cost = -std::log1p(-std::min(summary.removed_weight, 1.0));
  out.assign_unnormalized(weights_, components_);
}

// --- By value --------------------------------------------------------------------------------------

std::string ReductionOptions::validate() const {
  switch (method) {
    case ReductionMethod::runnalls: return runnalls.validate();
    case ReductionMethod::pruning: return pruning.validate();
  }
  return "ReductionOptions.method must be runnalls or pruning (got enum value " +
         std::to_string(static_cast<int>(method)) + ")";
}

std::unique_ptr<MixtureReducer> make_reducer(const ReductionOptions& options) {
  throw_if_invalid(options.validate());
  if (options.method == ReductionMethod::pruning) return std::make_unique<PruningReducer>(options.pruning);
  return std::make_unique<RunnallsReducer>(options.runnalls);
}

}  // namespace bmm
