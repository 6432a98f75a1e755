// bmm: command-line access to the Bingham library. Every result is JSON (or CSV for samples) on
// standard output; every failure is ONE line "bmm[ <cmd>]: error: ..." on standard error, exit 2.
#include "common.hpp"

#include "bmm/kernels/simd_target.hpp"

#include <cstddef>
#include <exception>
#include <iostream>
#include <new>
#include <stdexcept>
#include <string>

#ifndef BMM_VERSION
#error "BMM_VERSION comes from tools/CMakeLists.txt (the project() version)"
#endif

namespace {

// The subcommand the user named: the first argument that is one (the top level takes no values).
std::string subcommand_name(int argc, char** argv, const bmm::cli::Commands& commands) {
  for (int i = 1; i < argc; ++i)
    for (const auto& c : commands)
      if (c.app->get_name() == argv[i]) return c.app->get_name();
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bmm " BMM_VERSION ": Bingham distributions on S^3 for 3-D orientations "
               "(unit quaternions w,x,y,z; Hamilton product)",
               "bmm"};
  // The SIMD target is chosen on first use (BMM_SIMD or the CPU); an invalid BMM_SIMD is reported
  // as any other error.
  app.set_version_flag("--version", [] {
    std::string supported;
    for (const bmm::SimdTarget t : bmm::simd_targets_supported())
      (supported += supported.empty() ? "" : " ") += bmm::simd_target_name(t);
    return "bmm " BMM_VERSION "\nsimd: " + std::string(bmm::simd_target_name(bmm::simd_target())) +
           " (supported here: " + supported + "; BMM_SIMD forces one)";
  });
  // At most one; "none" is reported after parsing, so that an unknown flag is named first.
  app.require_subcommand(0, 1);
  app.footer(
      "Bingham JSON: {\"kappa\": [k1, k2, k3], \"V\": [v1, v2, v3, v4]}, v_i = [w, x, y, z] the columns of V, "
      "v4 the mode, k_i <= 0.\n"
      "Samples CSV: header w,x,y,z (optional weight column), one unit quaternion per line.\n"
      "Exit status: 0 success (and --help, --version), 2 any error (one line on stderr; nothing on stdout, except the complete lines fuse wrote before it).\n"
      "See docs/cli.md.");
  bmm::cli::Commands commands;
  bmm::cli::add_normconst_command(app, commands);
  bmm::cli::add_sample_command(app, commands);
  bmm::cli::add_fit_command(app, commands);
  bmm::cli::add_distribution_commands(app, commands);
  bmm::cli::add_fuse_command(app, commands);
  bmm::cli::add_synth_command(app, commands);
  bmm::cli::add_sweep_command(app, commands);
  bmm::cli::add_egi_command(app, commands);
  bmm::cli::add_plot_errors_command(app, commands);

  const std::string command = subcommand_name(argc, argv, commands);
  std::string names;
  for (const auto& c : commands) names += (names.empty() ? "" : ", ") + c.app->get_name();
  // The first argument that is not a flag must be a subcommand (the top level has no positionals).
  if (argc > 1 && argv[1][0] != '-' && command.empty())
    return bmm::cli::report_error("", "unknown subcommand '" + std::string(argv[1]) + "' (expected one of " + names + ")");
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --help-all, --version: print to stdout, exit 0
    app.exit(e, std::cout, std::cerr);
    std::cout.flush();
    return std::cout ? 0 : bmm::cli::report_error(command, "cannot write to standard output");
  } catch (const CLI::ParseError& e) {
    return bmm::cli::report_error(command, std::string(e.what()) + " (see 'bmm " + (command.empty() ? "" : command + " ") + "--help')");
  } catch (const std::exception& e) {  // --version with a BMM_SIMD this CPU cannot run
    return bmm::cli::report_error(command, e.what());
  }
  if (app.get_subcommands().empty())
    return bmm::cli::report_error("", "a subcommand is required: one of " + names + " (see 'bmm --help')");
  try {
    for (const auto& c : commands)
      if (c.app->parsed()) c.run();
  } catch (const std::bad_alloc&) {
    return bmm::cli::report_error(command, "out of memory");
  } catch (const std::length_error& e) {  // a vector asked for more than max_size(), e.g. -n 1e19
    return bmm::cli::report_error(command, std::string("requested size too large (") + e.what() + ")");
  } catch (const std::exception& e) {
    return bmm::cli::report_error(command, e.what());
  }
  return 0;
}
