// bmm fuse: sequential orientation fusion of a measurement sequence (paper II.C, III), one MAP
// estimate per view on standard output as CSV `view,w,x,y,z[,error_deg]` or as JSON lines, each
// written and flushed as soon as its view is fused, so that the lines before an error are kept.
//
// The baselines of bmm/engine/baselines.hpp (paper Fig. 3) write the same lines: raw (the estimate
// after view t is z_t), average (Markley's average of z_0..z_t; both use no measurement model, so
// they need rotation measurements and know no symmetry) and histogram (the exact posterior of the
// chosen model on a fixed rotation grid, its MAP the grid rotation of largest posterior).
//
// Files: fuse_setup.cpp (the flags and their checks), filter_setup.cpp (the model and the filter),
// fuse_run.cpp (the run loop), fuse_writers.cpp (the output lines); here the command's flags.
#include "common.hpp"
#include "filter_setup.hpp"
#include "fuse_run.hpp"
#include "fuse_setup.hpp"
#include "fuse_writers.hpp"

#include "bmm/engine/baselines.hpp"
#include "bmm/engine/filters.hpp"
#include "bmm/models/symmetry_group.hpp"

#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <utility>

namespace bmm::cli {
namespace {

using namespace fuse;

/// The CLI's sink: the notes to standard error, the lines to standard output (flushed per view).
class StdoutSink final : public FuseSink {
 public:
  explicit StdoutSink(bool json) : json_(json) {}
  void note(const std::string& text) override { std::cerr << "bmm fuse: note: " << text << '\n'; }
  void begin(bool truth) override { write_header(json_, truth); }
  void estimate(std::uint64_t view, ViewEstimate&& out, const std::optional<Quaternion>& truth) override {
    write_estimate(view, std::move(out), truth, json_);
  }

 private:
  bool json_;
};

}  // namespace

void add_fuse_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<FuseArgs>();
  const SmcOptions smc;
  const MultiplyReduceOptions mr;
  CLI::App* cmd = app.add_subcommand(
      "fuse", "fuse a measurement sequence view by view (MAP estimate per view: CSV view,w,x,y,z on stdout)");
  cmd->add_option("sequence", args->sequence,
                  "(required) gaussian/symmetric: rotation sequence CSV view,w,x,y,z; views: view sequence CSV "
                  "view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_{D-1}; either may add the motion u_t of a moving object "
                  "as columns u_w,u_x,u_y,u_z (smc, mr predict with it); - = stdin")
      ->type_name("SEQUENCE.csv");
  cmd->add_option("--filter", args->filter,
                  "smc (default): sequential Monte Carlo (II.C.2); mr: multiply & reduce (II.C.1); baselines "
                  "(Fig. 3): raw: z_t itself; average: Markley's average of z_0..z_t (raw, average: no --model, "
                  "rotation sequences only); histogram: the model's posterior on a rotation grid, its best "
                  "grid rotation")
      ->type_name("smc|mr|raw|average|histogram");
  cmd->add_option("--model", args->model,
                  "(required; none with --filter raw, average) gaussian: p_G (eq. 15-17); symmetric: p_S, one component per symmetry rotation; "
                  "views: view classification (III-B)")
      ->type_name("gaussian|symmetric|views");
  cmd->add_option("--kappa", args->kappa,
                  "gaussian/symmetric: measurement concentration, K = kappa (1,1,1), < 0 (default " +
                      format_number(kDefaultKappa) + ")")
      ->type_name("K");
  cmd->add_option("--alpha", args->alpha,
                  "gaussian: noise,outlier weights (default 0.95,0.05); symmetric: one weight per rotation of the "
                  "group in its order (--folds: 0, +step, -step, ..., 180 last) then the uniform's (default 0.45 for "
                  "the identity, 0.45 shared by the other rotations, 0.1: 0.45,0.15,0.15,0.15,0.1 for 4 folds); sum 1 "
                  "(within 2%: divided by the sum, with a note)")
      ->type_name("A1,A2,...");
  cmd->add_option("--particles", args->particles,
                  "smc only: particles M (default " + std::to_string(smc.particles) + ", at most 10^8 and the memory limit)")
      ->type_name("M");
  cmd->add_option("--nmax", args->nmax,
                  "mr only: components kept after each step, N_max (default " + std::to_string(mr.n_max) +
                      ", at most 10^4 and the memory limit)")
      ->type_name("N");
  cmd->add_option("--grid", args->grid,
                  "histogram only: rotations G of its super-Fibonacci grid, at most 10^7 (default " +
                      std::to_string(HistogramOptions{}.rotations) +
                      ": spacing 2 (pi^2/G)^(1/3) rad = 3.7 deg)")
      ->type_name("G");
  cmd->add_option("--symmetry-axis", args->symmetry_axis, "symmetric only: the object-frame axis (default 0,0,1)")
      ->type_name("X,Y,Z");
  cmd->add_option("--folds", args->folds,
                  "symmetric only: n of the n-fold rotation group about the axis (default " +
                      std::to_string(kDefaultFolds) + ", at most " + std::to_string(kMaxFolds) + ")")
      ->type_name("N");
  cmd->add_option("--symmetry-group", args->symmetry_group,
                  "symmetric only: the object's symmetry group instead of --folds: C<n> (n-fold about the axis), D<n> "
                  "(order 2n: C<n> and n half turns about axes perpendicular to it, the first the second axis), T, O, I "
                  "(orders 12, 24, 60: the half turns about the axis, the second axis and their cross product are "
                  "elements; for O quarter turns; docs/formats.md)")
      ->type_name("GROUP");
  cmd->add_option("--symmetry-second-axis", args->symmetry_second_axis,
                  "--symmetry-group D<n>, T, O, I: the group's second axis, perpendicular to --symmetry-axis (default 1,0,0)")
      ->type_name("X,Y,Z");
  cmd->add_option("--symmetry-rotations", args->symmetry_rotations,
                  "symmetric only: the group as a CSV w,x,y,z of its rotations (object frame), identity first, closed "
                  "under the product within " +
                      format_number(kSymmetryToleranceDeg) + " deg")
      ->type_name("FILE.csv");
  cmd->add_option("--symmetry", args->symmetry,
                  "symmetric only: continuous: also symmetric under every rotation about --symmetry-axis (a "
                  "cylinder; components with k3 = 0); the group is then C1, or D1 for alike ends")
      ->type_name("continuous");
  cmd->add_option("--directions", args->directions,
                  "views only (required): CSV x,y,z of the D training directions (object frame, object to camera)")
      ->type_name("DIRS.csv");
  cmd->add_option("--view-kappa", args->view_kappa,
                  "views only: concentration off each viewing circle, < 0 (default " +
                      format_number(kDefaultViewKappa) + ")")
      ->type_name("K");
  cmd->add_option("--truth", args->truth, "the true orientation: adds error_deg, the angle to it in degrees")
      ->type_name("W,X,Y,Z");
  cmd->add_option("--truth-file", args->truth_file,
                  "the true orientation per view, CSV view,w,x,y,z (a row for every view of the sequence; a moving "
                  "object's): adds error_deg; excludes --truth")
      ->type_name("TRUTH.csv");
  cmd->add_option("--process-kappa", args->process_kappa,
                  "smc, mr: process noise of a moving object, n_t ~ Bingham K = KP (1,1,1), mode identity, < 0; "
                  "predicts x_t = n_t o u_t o x_{t-1} before each view but the first (u_t from the sequence's "
                  "u_w,u_x,u_y,u_z columns, the identity without them). Without it and without u columns the "
                  "object is static")
      ->type_name("KP");
  cmd->add_option("--seed", args->seed,
                  "smc, mr: 64-bit seed (default 0) of the SMC filter and of the MAP sampling (view v uses a seed "
                  "derived from S and v); same output on any thread count")
      ->type_name("S");
  cmd->add_option("--threads", args->threads,
                  "smc, mr: threads of the filter and the MAP search; 0 = all cores (default), more than the cores: the cores")
      ->type_name("T");
  cmd->add_flag("--json", args->json,
                "JSON lines instead of CSV: view, w, x, y, z, [error_deg,] log_density (null for raw, average) "
                "and the step summary");
  cmd->footer("Flags that do not apply to the chosen filter or model are errors. Lines are written (and flushed) "
              "as soon as each view is fused.");
  commands.push_back({cmd, [args] {
                      StdoutSink sink(args->json);
                      run_fuse(*args, sink);
                    }});
}

}  // namespace bmm::cli
