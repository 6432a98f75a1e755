// bmm sample: draws from a Bingham distribution read from JSON, writes CSV w,x,y,z.
#include "common.hpp"
#include "limits.hpp"

#include "bmm/io/samples_csv.hpp"
#include "bmm/models/sampling.hpp"

#include <iostream>
#include <limits>
#include <memory>
#include <stdexcept>

namespace bmm::cli {
namespace {

struct SampleArgs {
  std::string file;
  std::string n;
  std::string seed = "0";
  std::string method = "exact";
  std::string burn_in;   // empty: SamplingOptions' default
  std::string thinning;  // empty: SamplingOptions' default
};

SamplingOptions sampling_options(const SampleArgs& args) {
  SamplingOptions options;
  if (args.method == "exact") {
    options.method = SamplingMethod::exact;
    // Silently ignoring them would let a user believe they had an effect.
    if (!args.burn_in.empty() || !args.thinning.empty())
      throw std::invalid_argument("--burn-in and --thinning apply to --method mh only");
  } else if (args.method == "mh") {
    options.method = SamplingMethod::metropolis_hastings;
  } else {
    throw std::invalid_argument("--method: '" + args.method + "' is not one of mh, exact");
  }
  // SamplingOptions::validate's ranges, checked here so that the message names the flag.
  if (!args.burn_in.empty()) options.burn_in = static_cast<int>(parse_count(args.burn_in, "--burn-in", 1000000));
  if (!args.thinning.empty()) {
    options.thinning = static_cast<int>(parse_count(args.thinning, "--thinning", 10000));
    if (options.thinning < 1) throw std::invalid_argument("--thinning: must be >= 1");
  }
  if (const std::string problem = options.validate(); !problem.empty()) throw std::invalid_argument(problem);
  return options;
}

void run_sample(const SampleArgs& args) {
  require(args.file, "B.json (the Bingham JSON file)");
  require(args.n, "-n");
  const SamplingOptions options = sampling_options(args);
  const std::uint64_t n = parse_count(args.n, "-n", kMaxSampleCount);
  const std::uint64_t seed = parse_count(args.seed, "--seed");
  // The chains' work, which the memory does not bound: n x thinning proposals (plus the burn-ins).
  if (options.method == SamplingMethod::metropolis_hastings &&
      static_cast<double>(n) * options.thinning > kMaxSampleProposals)
    throw std::invalid_argument("-n x --thinning: " + std::to_string(n) + " x " + std::to_string(options.thinning) +
                                " proposals; at most 10^10");
  check_memory("sample", sample_memory(n));
  const Bingham b = read_bingham(args.file);
  const QuaternionArray<double> samples = sample(b, static_cast<std::size_t>(n), seed, options);
  io::write_samples_csv(std::cout, samples);
  std::cout.flush();
  if (!std::cout) throw std::runtime_error("cannot write to standard output");
}

}  // namespace

void add_sample_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<SampleArgs>();
  const SamplingOptions defaults;
  CLI::App* cmd = app.add_subcommand("sample", "draw N samples of a Bingham distribution (CSV w,x,y,z on stdout)");
  cmd->add_option("file", args->file,
                  "(required) Bingham JSON {\"kappa\": [k1, k2, k3], \"V\": [v1, v2, v3, v4]}; - = stdin")
      ->type_name("B.json");
  cmd->add_option("-n,--count", args->n, "(required) number of samples, at most 10^9 and the memory limit")->type_name("N");
  cmd->add_option("--seed", args->seed,
                  "64-bit seed (default 0); the output depends only on (seed, N, options), "
                  "not on the thread count")
      ->type_name("S");
  cmd->add_option("--method", args->method,
                  "exact (default): Kent-Ganeiber-Mardia rejection, i.i.d.; "
                  "mh: Glover's Metropolis-Hastings with an ACG proposal")
      ->type_name("mh|exact");
  cmd->add_option("--burn-in", args->burn_in,
                  "mh only: proposals discarded at the start of each chain, at most 10^6 (default " +
                      std::to_string(defaults.burn_in) + ")")
      ->type_name("B");
  cmd->add_option("--thinning", args->thinning,
                  "mh only: keep every T-th state of the chain, 1 to 10^4 (default " +
                      std::to_string(defaults.thinning) + ")")
      ->type_name("T");
  commands.push_back({cmd, [args] { run_sample(*args); }});
}

}  // namespace bmm::cli
