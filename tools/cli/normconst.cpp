// bmm normconst: the normalization constant F(K) of paper eq. 4 and its derivatives.
#include "common.hpp"

#include "bmm/kernels/normalizer.hpp"

#include <cmath>
#include <memory>

namespace bmm::cli {
namespace {

struct NormconstArgs {
  std::string kappa;
  bool hessian = false;
};

// {"kappa", "F", "logF", "dlogF": [d1, d2, d3], "dlogF4"[, "hess_logF"]}, d_i = dlogF/dk_i = E[x_i^2].
void run_normconst(const NormconstArgs& args) {
  require(args.kappa, "--kappa");
  const std::vector<double> k = parse_numbers(args.kappa, 3, "--kappa");
  NormalizerDerivatives d;
  try {
    d = log_normalizer_derivatives({k[0], k[1], k[2]}, args.hessian);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--kappa: ") + e.what());  // out of [-1e12, 0]
  }
  nlohmann::ordered_json j;
  j["kappa"] = k;
  j["F"] = std::exp(d.log_F);
  j["logF"] = d.log_F;
  j["dlogF"] = {d.dlog_F[0], d.dlog_F[1], d.dlog_F[2]};
  j["dlogF4"] = d.dlog_F[3];
  if (args.hessian) {
    j["hess_logF"] = nlohmann::ordered_json::array();
    for (int r = 0; r < 4; ++r) {
      const auto row = d.hess_log_F.row(r);
      j["hess_logF"].push_back({row[0], row[1], row[2], row[3]});
    }
  }
  print_json(j);
}

}  // namespace

void add_normconst_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<NormconstArgs>();
  CLI::App* cmd = app.add_subcommand(
      "normconst",
      "F(K) = Int_{S^3} exp(sum_i k_i x_i^2) dS (F(0) = 2 pi^2), log F and dlogF/dk_i = E[x_i^2]");
  cmd->add_option("--kappa", args->kappa, "(required) k1,k2,k3: three concentrations, each finite and <= 0 (k4 = 0)")
      ->type_name("K1,K2,K3");
  cmd->add_flag("--hessian", args->hessian, "also print hess_logF, the 4x4 Hessian of log F in (k1, k2, k3, k4)");
  cmd->footer(
      "Output: {\"kappa\": [k1, k2, k3], \"F\": F, \"logF\": log F, \"dlogF\": [d1, d2, d3], \"dlogF4\": d4"
      "[, \"hess_logF\": [[...] x 4]]} with d_i = dlogF/dk_i; d1 + d2 + d3 + d4 = 1.");
  commands.push_back({cmd, [args] { run_normconst(*args); }});
}

}  // namespace bmm::cli
