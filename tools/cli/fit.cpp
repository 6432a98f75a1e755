// bmm fit: maximum-likelihood Bingham from samples (CSV) or from scatter eigenvalues.
#include "common.hpp"

#include "bmm/io/bingham_json.hpp"
#include "bmm/io/samples_csv.hpp"
#include "bmm/models/fit.hpp"

#include <cmath>
#include <memory>
#include <stdexcept>

namespace bmm::cli {
namespace {

struct FitArgs {
  std::string file;
  std::string moments;
  std::string min_kappa;  // empty: FitOptions' default
};

// --moments m1,m2,m3,m4: the principal frame is the standard basis, so V = I and only K is fitted.
Bingham fit_moments(const std::string& text, const FitOptions& options) {
  const std::vector<double> m = parse_numbers(text, 4, "--moments");
  const double sum = m[0] + m[1] + m[2] + m[3];
  if (!(std::abs(sum - 1) <= 1e-9))
    throw std::invalid_argument("--moments: the scatter eigenvalues must sum to 1, got " + format_number(sum));
  try {
    return Bingham(fit_concentrations({m[0], m[1], m[2]}, options), Eigen::Matrix4d::Identity());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--moments: ") + e.what());
  }
}

Bingham fit_samples(const std::string& path, const FitOptions& options) {
  const Input input = read_input(path);
  const io::SampleSet set = io::parse_samples_csv(input.text, input.source);
  try {
    return fit_bingham(set.samples.view(), set.weights, options);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(input.source + ": " + e.what());  // e.g. weights summing to 0
  }
}

void run_fit(const FitArgs& args) {
  if (args.file.empty() == args.moments.empty())
    throw std::invalid_argument("give exactly one of SAMPLES.csv and --moments");
  FitOptions options;
  if (!args.min_kappa.empty()) options.min_kappa = parse_numbers(args.min_kappa, 1, "--min-kappa")[0];
  if (const std::string problem = options.validate(); !problem.empty())
    throw std::invalid_argument("--min-kappa: " + problem);  // the one option a user sets
  const Bingham b = args.file.empty() ? fit_moments(args.moments, options) : fit_samples(args.file, options);
  write_stdout(io::format_bingham_json(b));
}

}  // namespace

void add_fit_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<FitArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fit", "maximum-likelihood Bingham fit of samples, or of scatter eigenvalues (Bingham JSON on stdout)");
  cmd->add_option("samples", args->file, "CSV with header w,x,y,z and an optional weight column; - = stdin")
      ->type_name("SAMPLES.csv");
  cmd->add_option("--moments", args->moments,
                  "m1,m2,m3,m4: scatter eigenvalues in the principal frame (>= 0, sum 1, m4 the largest); "
                  "fits K with V = identity")
      ->type_name("M1,M2,M3,M4");
  cmd->add_option("--min-kappa", args->min_kappa,
                  "clamp for concentrations of (near-)degenerate scatter (default " +
                      format_number(FitOptions{}.min_kappa) + ")")
      ->type_name("K");
  cmd->footer("Give exactly one of SAMPLES.csv and --moments.");
  commands.push_back({cmd, [args] { run_fit(*args); }});
}

}  // namespace bmm::cli
