// bmm egi: the EGI plot of a Bingham or a Bingham mixture (paper Figs. 1-2, bmm/experiments/egi.hpp) as a
// PNG heat map with a colour bar, drawn with cairo (figures.hpp); a JSON summary (peak direction and
// density) goes to stdout.
#include "common.hpp"
#include "figures.hpp"
#include "limits.hpp"
#include "png.hpp"

#include "bmm/engine/reduction.hpp"
#include "bmm/io/bingham_json.hpp"
#include "bmm/io/mixture_json.hpp"
#include "bmm/experiments/egi.hpp"

#include <memory>
#include <stdexcept>
#include <string>

namespace bmm::cli {
namespace {

/// Upper bound of each --bins count (their product: EgiGrid's 2^26).
constexpr std::uint64_t kMaxBins = 8192;

struct EgiArgs {
  std::string file;
  std::string n = "100000";
  std::string seed = "0";
  std::string point = "1,1,1";
  std::string bins = "360,180";
  std::string width = "900", height = "460";
  std::string reduce;  // empty: no reduction
  std::string title;
  std::string out;
};

/// A mixture from mixture JSON (has "components") or a one-component mixture from Bingham JSON.
BinghamMixture read_distribution(const std::string& path) {
  const Input input = read_input(path);
  io::check_json_depth(input.text, input.source);
  const auto j = nlohmann::json::parse(input.text, nullptr, /*allow_exceptions=*/false);
  if (j.is_object() && j.contains("components")) return io::parse_mixture_json(input.text, input.source);
  // Also reports syntax errors with line and column.
  return BinghamMixture(io::parse_bingham_json(input.text, input.source));
}

int side_flag(const std::string& text, std::string_view flag) {
  const std::uint64_t v = parse_count(text, flag, kMaxImageSide);
  if (v < 1) throw std::invalid_argument(std::string(flag) + ": must be >= 1");
  return static_cast<int>(v);
}

void run_egi(const EgiArgs& args) {
  require(args.file, "INPUT.json (a Bingham or mixture JSON file)");
  require(args.out, "-o OUT.png");
  EgiOptions options;
  options.samples = static_cast<std::size_t>(parse_count(args.n, "-n", kMaxEgiSamples));
  if (options.samples < 1) throw std::invalid_argument("-n: must be >= 1");
  options.seed = parse_count(args.seed, "--seed");
  const std::vector<double> p = parse_numbers(args.point, 3, "--point");
  options.point = Eigen::Vector3d(p[0], p[1], p[2]);
  if (!is_direction(options.point)) throw std::invalid_argument("--point: must be a nonzero vector");
  const auto comma = args.bins.find(',');
  if (comma == std::string::npos) throw std::invalid_argument("--bins: expected LON,LAT (two counts), got '" + args.bins + "'");
  options.grid.longitude_bins = static_cast<std::size_t>(parse_count(args.bins.substr(0, comma), "--bins (longitude)", kMaxBins));
  options.grid.latitude_bins = static_cast<std::size_t>(parse_count(args.bins.substr(comma + 1), "--bins (latitude)", kMaxBins));
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument("--bins: " + e);
  HeatMapOptions picture;
  picture.width = side_flag(args.width, "--width");
  picture.height = side_flag(args.height, "--height");
  check_heat_map_size(picture);
  check_memory("egi", egi_memory({options.samples, options.grid.size(), static_cast<std::uint64_t>(picture.width),
                                   static_cast<std::uint64_t>(picture.height)}));
  std::size_t reduce_to = 0;
  if (!args.reduce.empty()) {
    reduce_to = static_cast<std::size_t>(parse_count(args.reduce, "--reduce", UINT32_MAX));
    if (reduce_to < 1) throw std::invalid_argument("--reduce: must be >= 1");
  }

  BinghamMixture mixture = read_distribution(args.file);
  const std::size_t input_components = mixture.size();
  nlohmann::ordered_json summary;
  if (reduce_to > 0) {
    RunnallsReducer reducer;
    mixture = reducer.reduce(mixture, reduce_to);
    summary["reduction"] = {{"reducer", reducer.name()},
                            {"input_components", reducer.summary().input_components},
                            {"output_components", reducer.summary().output_components},
                            {"merges", reducer.summary().merges},
                            {"total_cost", reducer.summary().total_cost}};
  }
  const EgiHistogram h = egi(mixture, options);
  picture.title = args.title.empty() ? "EGI, n = " + std::to_string(options.samples) +
                                           ", " + std::to_string(mixture.size()) + " component" +
                                           (mixture.size() == 1 ? "" : "s")
                                     : args.title;
  const Canvas image = draw_heat_map(h, picture);
  write_png(args.out, image);

  const std::size_t peak = h.peak_bin();
  const Eigen::Vector3d centre = h.grid.bin_center(peak / h.grid.longitude_bins, peak % h.grid.longitude_bins);
  summary["output"] = args.out;
  summary["width"] = image.width();
  summary["height"] = image.height();
  summary["samples"] = h.samples;
  summary["components"] = mixture.size();
  summary["input_components"] = input_components;
  summary["point"] = {h.point.x(), h.point.y(), h.point.z()};
  summary["bins"] = {h.grid.longitude_bins, h.grid.latitude_bins};
  summary["bin_solid_angle"] = h.grid.bin_solid_angle();
  summary["peak_direction"] = {centre.x(), centre.y(), centre.z()};
  summary["peak_density"] = h.density[peak];
  summary["peak_count"] = h.counts[peak];
  print_json(summary);
}

}  // namespace

void add_egi_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<EgiArgs>();
  CLI::App* cmd = app.add_subcommand(
      "egi", "EGI plot (paper Figs. 1-2): rotate a point by sampled rotations, histogram on the sphere, PNG heat map");
  cmd->add_option("file", args->file,
                  "(required) Bingham JSON or mixture JSON (recognized by its \"components\" field); - = stdin")
      ->type_name("INPUT.json");
  cmd->add_option("-o,--output", args->out, "(required) the PNG file, written atomically (nothing on error)")
      ->type_name("OUT.png");
  cmd->add_option("-n,--count", args->n, "number of sampled rotations (default 100000, the paper's; at most 10^9 and the memory limit)")->type_name("N");
  cmd->add_option("--seed", args->seed, "64-bit seed of the sampler (default 0)")->type_name("S");
  cmd->add_option("--point", args->point, "the base point p, normalized (default 1,1,1: the paper's)")
      ->type_name("X,Y,Z");
  cmd->add_option("--bins", args->bins,
                  "equal-area histogram: LON columns of longitude, LAT bands of equal z (default 360,180; each at most 8192, "
                  "LON x LAT at most 2^26)")
      ->type_name("LON,LAT");
  cmd->add_option("--width", args->width, "image width in pixels (default 900, at most 8192)")->type_name("W");
  cmd->add_option("--height", args->height, "image height in pixels (default 460, at most 8192)")->type_name("H");
  cmd->add_option("--reduce", args->reduce,
                  "first reduce the mixture to at most N components with Runnalls' greedy merge (paper eq. 14, Fig. 2)")
      ->type_name("N");
  cmd->add_option("--title", args->title, "title line (default: n and the component count)")->type_name("TEXT");
  cmd->footer("The map is the Lambert cylindrical equal-area projection: longitude -180..180 deg left to right, "
              "equal steps of z = sin(latitude) top (north) to bottom, so every bin has the same solid angle "
              "4 pi / (LON LAT). Colour: viridis, linear from 0 to the peak density in 1/sr (colour bar). "
              "A JSON summary (peak direction and density, reduction) goes to stdout.");
  commands.push_back({cmd, [args] { run_egi(*args); }});
}

}  // namespace bmm::cli
