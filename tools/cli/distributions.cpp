// bmm product / kl / entropy: closed-form operations on Bingham distributions read from JSON.
#include "common.hpp"

#include "bmm/io/bingham_json.hpp"

#include <memory>

namespace bmm::cli {
namespace {

struct PairArgs {
  std::string a, b;
};

const char* const kFileHelp = "(required) Bingham JSON {\"kappa\": [k1, k2, k3], \"V\": [v1, v2, v3, v4]}; - = stdin";

// Both Binghams of a two-file command, after checking the arguments (before reading any).
std::pair<Bingham, Bingham> read_pair(const PairArgs& args) {
  require(args.a, "A.json");
  require(args.b, "B.json");
  check_stdin_once({args.a, args.b});
  Bingham a = read_bingham(args.a);
  return {std::move(a), read_bingham(args.b)};
}

// Normalized product plus log Int A B dS (the factor mixture-product weights need).
void run_product(const PairArgs& args) {
  const auto [a, b] = read_pair(args);
  const BinghamProduct p = multiply(a, b);
  write_stdout(io::format_bingham_json(p.product, {{"log_integral", p.log_integral}}));
}

void run_kl(const PairArgs& args) {
  const auto [a, b] = read_pair(args);
  nlohmann::ordered_json j;
  j["kl"] = kl_divergence(a, b);
  print_json(j);
}

void run_entropy(const PairArgs& args) {
  require(args.a, "A.json");
  nlohmann::ordered_json j;
  j["entropy"] = read_bingham(args.a).entropy();
  print_json(j);
}

}  // namespace

void add_distribution_commands(CLI::App& app, Commands& commands) {
  auto product = std::make_shared<PairArgs>();
  CLI::App* cmd = app.add_subcommand(
      "product", "normalized product of two Bingham densities (Bingham JSON plus \"log_integral\" = log Int A B dS)");
  cmd->add_option("a", product->a, kFileHelp)->type_name("A.json");
  cmd->add_option("b", product->b, kFileHelp)->type_name("B.json");
  commands.push_back({cmd, [product] { run_product(*product); }});

  auto kl = std::make_shared<PairArgs>();
  cmd = app.add_subcommand("kl", "KL(A || B) in nats (closed form): {\"kl\": ...}");
  cmd->add_option("a", kl->a, kFileHelp)->type_name("A.json");
  cmd->add_option("b", kl->b, kFileHelp)->type_name("B.json");
  commands.push_back({cmd, [kl] { run_kl(*kl); }});

  auto entropy = std::make_shared<PairArgs>();
  cmd = app.add_subcommand("entropy",
                           "differential entropy in nats w.r.t. the surface measure of S^3: {\"entropy\": ...}");
  cmd->add_option("a", entropy->a, kFileHelp)->type_name("A.json");
  commands.push_back({cmd, [entropy] { run_entropy(*entropy); }});
}

}  // namespace bmm::cli
