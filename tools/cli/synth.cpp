// bmm synth: seeded synthetic data that mimic the paper's experiments (sec. III; the generators of
// bmm/models/synthetic.hpp), written as the sequence files `bmm fuse` reads plus the ground truth.
//
//   valve|control|filter   DIR/sequence.csv (view,w,x,y,z), DIR/truth.json
//   bunny|mug              DIR/directions.csv (x,y,z), DIR/seq_00.csv ... (view,cam_w,...,p_27), DIR/truth.json
//
// Everything is generated and formatted in memory first; then every file is written to a temporary
// file in DIR and, once all are written, each is renamed onto its name. A failure before the renames
// (a bad flag, DIR not creatable, a target that is a directory, a failed write) leaves nothing behind:
// no file, and DIR removed again if this run created it.
#include "common.hpp"

#include "bmm/io/sequence.hpp"
#include "bmm/io/text.hpp"
#include "bmm/models/synthetic.hpp"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace bmm::cli {
namespace {

namespace fs = std::filesystem;

/// Upper bounds for the count flags: far above the paper's 20, low enough that nothing absurd is
/// allocated (views x sequences x 28 probabilities).
constexpr std::uint64_t kMaxViews = 1000000;
constexpr std::uint64_t kMaxSequences = 1000;

struct SynthArgs {
  std::string object;
  std::string out_dir;
  std::string seed = "0";
  std::string views, sequences;  // empty: the paper's 20
};

struct OutputFile {
  std::string name;
  std::string text;
};

using OrderedJson = nlohmann::ordered_json;

OrderedJson quaternion_json(const Quaternion& q) { return OrderedJson::array({q.w, q.x, q.y, q.z}); }
OrderedJson vector_json(const Eigen::Vector3d& v) { return OrderedJson::array({v.x(), v.y(), v.z()}); }

std::vector<OutputFile> rotation_files(RotationObject object, const RotationExperimentOptions& o,
                                       const RotationExperiment& e) {
  io::RotationSequence sequence;
  for (std::size_t t = 0; t < e.measurements.size(); ++t) {
    sequence.views.push_back(t);
    sequence.orientations.push_back(e.measurements[t]);
  }
  OrderedJson truth;
  truth["object"] = std::string(object_name(object));
  truth["seed"] = o.seed;
  truth["orientation"] = quaternion_json(e.truth);
  OrderedJson g;
  g["views"] = o.views;
  g["error_quantile_deg"] = o.error_quantile_deg;
  g["quantile_probability"] = o.quantile_probability;
  g["sigma_deg"] = e.sigma_deg;
  g["symmetry_axis"] = vector_json(o.symmetry_axis.normalized());
  g["symmetry_folds"] = o.symmetry_folds;
  g["flips"] = o.flips;
  g["late_flips"] = o.late_flips;
  g["late_views"] = o.late_views;
  truth["generator"] = std::move(g);
  OrderedJson measurements = OrderedJson::array();
  for (std::size_t t = 0; t < e.measurements.size(); ++t) {
    OrderedJson m;
    m["view"] = t;
    m["error_deg"] = angular_distance_deg(e.measurements[t], e.truth);
    m["noise_deg"] = e.noise_deg[t];
    m["flip_deg"] = e.flip_deg[t];
    measurements.push_back(std::move(m));
  }
  truth["measurements"] = std::move(measurements);
  return {{"sequence.csv", io::format_rotation_sequence_csv(sequence)}, {"truth.json", io::format_json(truth.dump())}};
}

std::string sequence_file_name(std::size_t index, std::size_t count) {
  std::string digits = std::to_string(index);
  const std::size_t width = std::max<std::size_t>(2, std::to_string(count - 1).size());
  return "seq_" + std::string(width - digits.size(), '0') + digits + ".csv";
}

std::vector<OutputFile> view_files(ViewObject object, const ViewExperimentOptions& o, const ViewExperiment& e) {
  std::vector<OutputFile> files;
  files.push_back({"directions.csv", io::format_directions_csv(e.training_directions)});
  OrderedJson truth;
  truth["object"] = std::string(object_name(object));
  truth["seed"] = o.seed;
  OrderedJson g;
  g["sequences"] = o.sequences;
  g["views"] = o.views;
  g["view_sigma_deg"] = o.view_sigma_deg;
  g["symmetry_confusion"] = o.symmetry_confusion;
  g["symmetry_axis"] = vector_json(o.symmetry_axis.normalized());
  g["concentration"] = o.concentration;
  g["min_training_separation_deg"] = o.min_training_separation_deg;
  g["probability_floor"] = o.probability_floor;
  truth["generator"] = std::move(g);
  OrderedJson sequences = OrderedJson::array();
  const std::size_t D = e.training_directions.size();
  for (std::size_t s = 0; s < e.sequences.size(); ++s) {
    const SyntheticViewSequence& seq = e.sequences[s];
    io::ViewSequence out;
    out.direction_count = D;
    out.cameras = seq.cameras;
    out.probabilities = seq.probabilities;
    OrderedJson views = OrderedJson::array();
    for (std::size_t i = 0; i < seq.size(); ++i) {
      out.views.push_back(i);
      OrderedJson v;
      v["view"] = i;
      v["direction"] = vector_json(seq.directions[i]);
      v["nearest"] = seq.nearest[i];
      views.push_back(std::move(v));
    }
    const std::string name = sequence_file_name(s, e.sequences.size());
    files.push_back({name, io::format_view_sequence_csv(out)});
    OrderedJson entry;
    entry["file"] = name;
    entry["orientation"] = quaternion_json(seq.truth);
    entry["views"] = std::move(views);
    sequences.push_back(std::move(entry));
  }
  truth["sequences"] = std::move(sequences);
  files.push_back({"truth.json", io::format_json(truth.dump())});
  return files;
}

// All files, or none: temporaries first, renamed once all are written (see the file comment).
void write_all(const fs::path& dir, const std::vector<OutputFile>& files) {
  std::error_code ec;
  // The first missing ancestor, the directory to remove again on failure.
  fs::path created;
  if (!fs::exists(dir, ec)) {
    created = dir;
    for (fs::path p = dir.parent_path(); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) created = p;
    if (!fs::create_directories(dir, ec) && ec)
      throw std::runtime_error(dir.string() + ": cannot create the directory (" + ec.message() + ")");
  } else if (!fs::is_directory(dir, ec)) {
    throw std::invalid_argument("--out-dir: " + dir.string() + " exists and is not a directory");
  }
  std::vector<fs::path> temporaries;
  const auto clean_up = [&] {
    std::error_code ignored;
    for (const auto& t : temporaries) fs::remove(t, ignored);
    if (!created.empty()) fs::remove_all(created, ignored);
  };
  try {
    for (const auto& f : files) {
      const fs::path target = dir / f.name;
      if (fs::is_directory(target, ec)) throw std::runtime_error(target.string() + ": is a directory (cannot replace it)");
    }
    for (const auto& f : files) {
      const fs::path target = dir / f.name;
      const fs::path temporary = dir / ("." + f.name + ".tmp-" + std::to_string(::getpid()));
      temporaries.push_back(temporary);
      try {
        io::write_text_file(temporary, f.text);
      } catch (const io::Error& e) {
        // Name the file the user asked for, with the system's reason.
        const std::string what = e.what();
        const auto reason = what.find(": cannot write");
        throw std::runtime_error(target.string() + (reason == std::string::npos ? ": cannot write" : what.substr(reason)));
      }
    }
    for (std::size_t i = 0; i < files.size(); ++i) {
      fs::rename(temporaries[i], dir / files[i].name, ec);
      if (ec) throw std::runtime_error((dir / files[i].name).string() + ": cannot write (" + ec.message() + ")");
    }
  } catch (...) {
    clean_up();
    throw;
  }
}

std::size_t count_flag(const std::string& text, std::string_view flag, std::uint64_t max) {
  const std::uint64_t n = parse_count(text, flag, max);
  if (n == 0) throw std::invalid_argument(std::string(flag) + ": must be >= 1");
  return static_cast<std::size_t>(n);
}

void run_synth(const SynthArgs& args) {
  require(args.object, "OBJECT (one of valve, control, filter, bunny, mug)");
  require(args.out_dir, "--out-dir DIR");
  const std::uint64_t seed = parse_count(args.seed, "--seed");

  std::vector<OutputFile> files;
  OrderedJson summary;
  summary["object"] = args.object;
  summary["seed"] = seed;
  summary["out_dir"] = args.out_dir;
  const auto rotation_object = [&]() -> std::optional<RotationObject> {
    if (args.object == "valve") return RotationObject::valve;
    if (args.object == "control") return RotationObject::control;
    if (args.object == "filter") return RotationObject::filter;
    return std::nullopt;
  }();
  if (rotation_object) {
    if (!args.sequences.empty())
      throw std::invalid_argument("--sequences applies to bunny and mug only (" + args.object + " is one sequence)");
    RotationExperimentOptions o = paper_rotation_options(*rotation_object);
    o.seed = seed;
    if (!args.views.empty()) o.views = count_flag(args.views, "--views", kMaxViews);
    // The late window only places the filter's flips; without flips it just has to fit.
    if (o.flips == 0) o.late_views = std::min(o.late_views, o.views);
    if (o.flips > 0 && o.views < o.late_views + (o.flips - o.late_flips))
      throw std::invalid_argument("--views " + std::to_string(o.views) + ": the filter needs at least " +
                                  std::to_string(o.late_views + o.flips - o.late_flips) + " views (" +
                                  std::to_string(o.late_flips) + " of its " + std::to_string(o.flips) +
                                  " flips fall in the last " + std::to_string(o.late_views) + " views, the others before them)");
    if (const std::string e = o.validate(); !e.empty())
      throw std::invalid_argument("--views " + std::to_string(o.views) + ": " + e);
    const RotationExperiment e = generate_rotation_experiment(o);
    files = rotation_files(*rotation_object, o, e);
    summary["truth"] = quaternion_json(e.truth);
    summary["sigma_deg"] = e.sigma_deg;
  } else if (args.object == "bunny" || args.object == "mug") {
    const ViewObject object = args.object == "bunny" ? ViewObject::bunny : ViewObject::mug;
    ViewExperimentOptions o = paper_view_options(object);
    o.seed = seed;
    if (!args.views.empty()) o.views = count_flag(args.views, "--views", kMaxViews);
    if (!args.sequences.empty()) o.sequences = count_flag(args.sequences, "--sequences", kMaxSequences);
    const ViewExperiment e = generate_view_experiment(o);
    files = view_files(object, o, e);
    OrderedJson truths = OrderedJson::array();
    for (const auto& s : e.sequences) truths.push_back(quaternion_json(s.truth));
    summary["truth"] = std::move(truths);
  } else {
    throw std::invalid_argument("OBJECT: '" + args.object + "' is not one of valve, control, filter, bunny, mug");
  }
  write_all(args.out_dir, files);
  OrderedJson names = OrderedJson::array();
  for (const auto& f : files) names.push_back(f.name);
  summary["files"] = std::move(names);
  print_json(summary);
}

}  // namespace

void add_synth_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "write seeded synthetic measurement sequences like the paper's (III-A, III-B) and their truth");
  cmd->add_option("object", args->object,
                  "(required) valve, control (unique pose), filter (4-fold symmetric): rotation sequences "
                  "(III-A); bunny, mug: view-classification sequences (III-B)")
      ->type_name("OBJECT");
  cmd->add_option("--out-dir", args->out_dir, "(required) directory for the files (created if missing)")
      ->type_name("DIR");
  cmd->add_option("--seed", args->seed, "64-bit seed (default 0); the files depend only on (OBJECT, S, counts)")
      ->type_name("S");
  cmd->add_option("--views", args->views,
                  "views per sequence (default 20, at most " + std::to_string(kMaxViews) +
                      "; filter: >= 11, its flips need the last ten and one earlier view)")
      ->type_name("N");
  cmd->add_option("--sequences", args->sequences,
                  "bunny/mug only: number of sequences (default 20, at most " + std::to_string(kMaxSequences) + ")")
      ->type_name("N");
  cmd->footer("Files (docs/formats.md): valve/control/filter: sequence.csv, truth.json; bunny/mug: directions.csv, "
              "seq_00.csv ..., truth.json. All are written to temporaries and renamed at the end: on an error "
              "nothing is written. A JSON summary (files, truth) goes to stdout.");
  commands.push_back({cmd, [args] { run_synth(*args); }});
}

}  // namespace bmm::cli
