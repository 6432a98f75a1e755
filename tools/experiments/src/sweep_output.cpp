// The sweep's output (sweep.hpp): ranking, the CSV and the Markdown table.
#include "bmm/experiments/sweep.hpp"

#include "sweep_support.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace bmm {
namespace {

using namespace sweep_detail;

// The shortest of %.15g, %.16g, %.17g that reads back as v: 0.95 stays "0.95", every value round-trips.
std::string num17(double v) {
  char b[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(b, sizeof b, "%.*g", digits, v);
    if (std::strtod(b, nullptr) == v) break;
  }
  return b;
}

#if defined(__GNUC__) && !defined(__clang__)  // GCC 12: false -Wrestrict in std::string's "x" + s (inlined)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
std::string join_alpha(std::span<const double> a, bool full) {
  std::string s;
  for (double v : a) s += (s.empty() ? "" : ";") + (full ? num17(v) : num(v));
  return s;
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace

std::vector<SweepRow> rank_rows(std::span<const Parametrization> all, std::span<const SweepMetrics> metrics) {
  if (all.size() != metrics.size()) throw std::invalid_argument("rank_rows: one metrics entry per parametrization expected");
  std::vector<SweepRow> rows(all.size());
  for (std::size_t i = 0; i < all.size(); ++i) rows[i] = {0, i, all[i], metrics[i]};
  std::stable_sort(rows.begin(), rows.end(), [](const SweepRow& a, const SweepRow& b) {
    if (a.metrics.avg_map_deg != b.metrics.avg_map_deg) return a.metrics.avg_map_deg < b.metrics.avg_map_deg;
    if (a.metrics.max_map_deg != b.metrics.max_map_deg) return a.metrics.max_map_deg < b.metrics.max_map_deg;
    return a.index < b.index;
  });
  for (std::size_t r = 0; r < rows.size(); ++r) rows[r].rank = r + 1;
  return rows;
}

std::string format_sweep_csv(std::span<const SweepRow> rows) {
  std::string out =
      "rank,index,fusion,particles,n_max,product_weights,model,alpha,kappa,avg_map_deg,max_map_deg,below_1,"
      "below_3,below_5,errors\n";
  for (const SweepRow& r : rows) {
    const Parametrization& p = r.parametrization;
    const SweepMetrics& m = r.metrics;
    out += std::to_string(r.rank) + "," + std::to_string(r.index) + "," + std::string(fusion_name(p.fusion)) + ",";
    out += (p.fusion == SweepFusion::smc ? std::to_string(p.particles) : "") + ",";
    out += (p.fusion == SweepFusion::mr ? std::to_string(p.n_max) : "") + ",";
    out += std::string(p.fusion == SweepFusion::mr ? (p.exact_product_weights ? "exact" : "dropped") : "") + ",";
    out += std::string(model_name(p.model)) + "," + join_alpha(p.alpha, true) + ",";
    out += (p.model == SweepModel::none ? "" : num17(p.kappa)) + ",";
    out += num17(m.avg_map_deg) + "," + num17(m.max_map_deg) + "," + num17(m.below_1) + "," + num17(m.below_3) + "," +
           num17(m.below_5) + "," + std::to_string(m.errors) + "\n";
  }
  return out;
}

std::string format_sweep_markdown(std::span<const SweepRow> rows, std::size_t max_rows) {
  const auto fixed = [](double v, int digits) {
    char b[40];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return std::string(b);
  };
  std::string out =
      "| rank | avg. MAP | max. MAP | < 1° | < 3° | < 5° | fusion | M / N_max | weights | model | alpha | kappa |\n"
      "| ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | --- | --- | --- | ---: |\n";
  const std::size_t n = max_rows == 0 ? rows.size() : std::min(max_rows, rows.size());
  for (std::size_t i = 0; i < n; ++i) {
    const SweepRow& r = rows[i];
    const Parametrization& p = r.parametrization;
    const SweepMetrics& m = r.metrics;
    std::string size;
    if (p.fusion == SweepFusion::smc) size = std::to_string(p.particles);
    if (p.fusion == SweepFusion::mr) size = std::to_string(p.n_max);
#if defined(__GNUC__) && !defined(__clang__)  // GCC 12: false -Wrestrict in std::string's "x" + s (inlined)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
    std::string alpha = p.alpha.empty() ? "" : "[" + join_alpha(p.alpha, false) + "]";
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
    std::replace(alpha.begin(), alpha.end(), ';', ',');
    out += "| " + std::to_string(r.rank) + " | " + fixed(m.avg_map_deg, 2) + "° | " + fixed(m.max_map_deg, 2) +
           "° | " + fixed(m.below_1, 2) + " | " + fixed(m.below_3, 2) + " | " + fixed(m.below_5, 2) + " | " +
           std::string(p.fusion == SweepFusion::smc ? "SMC" : p.fusion == SweepFusion::mr ? "M+R" : fusion_name(p.fusion)) +
           " | " + size + " | " +
           std::string(p.fusion == SweepFusion::mr ? (p.exact_product_weights ? "exact" : "dropped") : "") + " | " +
           std::string(p.model == SweepModel::gaussian ? "p_G" : p.model == SweepModel::symmetric ? "p_S" : "") +
           " | " + alpha + " | " + (p.model == SweepModel::none ? "" : num(p.kappa)) + " |\n";
  }
  return out;
}

}  // namespace bmm
