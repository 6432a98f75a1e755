// The same `bmm fuse` runs on every SIMD target the CPU supports (BMM_SIMD forcing each one), against
// the widest target's run: the docs' fuse examples (docs/cli.md, on docs/cli-examples).
//
// What is expected (docs/simd-targets.md, "Results across targets"): within a target a seed gives the
// same bits; across targets the rounding differs (fused multiply-adds, register widths and with them
// the order of horizontal sums), and through the samplers' accept/reject decisions and the resampler
// an SMC run becomes a different Monte Carlo run of the same filter. The bounds below are those of
// the statement, 3.6, 3.6 and 13 times the largest difference measured on x86-64 (SMC 0.14 deg,
// M+R 8.3e-4 deg, M+R with one component 7.8e-7 deg): a target whose kernels computed something
// else (a wrong lane, a lost tail) moves the MAP by degrees, not by these.
#include "bmm/kernels/simd_target.hpp"

#include "cli_process.hpp"
#include "fuse_output.hpp"
#include "temp_dir.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <string>
#include <vector>

namespace {

using namespace bmm::test;

const std::string kExamples = std::string(BMM_TEST_DATA_DIR) + "/../../docs/cli-examples/";

struct Example {
  const char* name;
  std::vector<std::string> args;  // after "fuse"
  double max_deg;                 // the largest MAP difference to the widest target allowed
};

std::vector<Example> examples() {
  const std::string truth = "0.5,0.5,-0.5,0.5";
  return {
      {"seq.csv, p_G, SMC", {kExamples + "seq.csv", "--model", "gaussian", "--truth", truth}, 0.5},
      {"seq.csv, p_G, M+R N_max 1",
       {kExamples + "seq.csv", "--model", "gaussian", "--filter", "mr", "--nmax", "1", "--truth", truth},
       1e-5},
      {"flipped.csv, p_S, SMC",
       {kExamples + "flipped.csv", "--model", "symmetric", "--alpha", ".25,.22,.22,.22,.1", "--truth", truth},
       0.5},
      {"views.csv, view model, SMC",
       {kExamples + "views.csv", "--model", "views", "--directions", kExamples + "dirs6.csv", "--truth", truth},
       0.5},
      {"views.csv, view model, M+R",
       {kExamples + "views.csv", "--model", "views", "--directions", kExamples + "dirs6.csv", "--filter", "mr",
        "--truth", truth},
       3e-3},
  };
}

std::vector<Estimate> fuse_with(const TempDir& dir, const Example& e, bmm::SimdTarget target) {
  std::vector<std::string> args = {"fuse"};
  args.insert(args.end(), e.args.begin(), e.args.end());
  RunOptions options;
  options.env = {"BMM_SIMD=" + std::string(bmm::simd_target_name(target))};
  const Run r = run_bmm(dir, args, "", "/dev/null", options);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  return parse_csv(r.out, /*with_error=*/true);
}

}  // namespace

TEST_CASE("fuse on every supported SIMD target: the docs' examples' MAPs within the stated bounds of the widest's") {
  const std::vector<bmm::SimdTarget> targets = bmm::simd_targets_supported();
  REQUIRE(!targets.empty());
  const bmm::SimdTarget widest = targets.back();
  if (targets.size() == 1) MESSAGE("one SIMD target here (" << bmm::simd_target_name(widest) << "): nothing to compare");
  TempDir dir;
  for (const Example& e : examples()) {
    const std::string name = e.name;
    CAPTURE(name);
    const std::vector<Estimate> reference = fuse_with(dir, e, widest);
    REQUIRE(!reference.empty());
    for (const bmm::SimdTarget t : targets) {
      if (t == widest) continue;
      CAPTURE(bmm::simd_target_name(t));
      const std::vector<Estimate> other = fuse_with(dir, e, t);
      REQUIRE(other.size() == reference.size());
      double worst = 0;
      for (std::size_t v = 0; v < reference.size(); ++v) {
        CHECK(other[v].view == reference[v].view);
        worst = std::max(worst, angle_deg(other[v].q, reference[v].q));
      }
      MESSAGE(std::string(e.name) << ": " << bmm::simd_target_name(t) << " vs " << bmm::simd_target_name(widest)
                     << ", largest MAP difference " << worst << " deg");
      CHECK(worst <= e.max_deg);
    }
    // The same target twice: the same bits (the CSV prints every digit).
    const std::vector<Estimate> again = fuse_with(dir, e, widest);
    REQUIRE(again.size() == reference.size());
    for (std::size_t v = 0; v < reference.size(); ++v) CHECK(again[v].q.wxyz() == reference[v].q.wxyz());
  }
}
