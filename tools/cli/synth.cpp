// bmm synth: seeded synthetic data that mimic the paper's experiments (sec. III; the generators of
// bmm/experiments/synthetic.hpp), written as the sequence files `bmm fuse` reads plus the ground truth.
//
//   valve|control|filter   DIR/sequence.csv (view,w,x,y,z), DIR/truth.json; with --motion (a moving
//                          object) sequence.csv adds u_w,u_x,u_y,u_z and DIR/truth.csv (view,w,x,y,z)
//                          holds the true orientation of every view
//   bunny|mug              DIR/directions.csv (x,y,z), DIR/seq_00.csv ... (view,cam_w,...,p_27), DIR/truth.json;
//                          with --motion each sequence adds the u columns and DIR/seq_00_truth.csv ...
//
// All files or none. Everything is generated and formatted in memory first; then every file is
// written to a temporary DIR/.NAME.tmp-PID. Once all are written they are installed one by one: an
// existing DIR/NAME is first renamed to DIR/.NAME.old-PID, then the temporary onto DIR/NAME. If any
// step fails (a bad flag, DIR not creatable, a target that is a directory, a failed write or rename)
// the run is rolled back: the new files already installed are removed, the old ones renamed back, the
// temporaries removed, and DIR removed again if this run created it. So on an error DIR holds what it
// held before, byte for byte. Only if a roll-back rename itself fails (the file system refusing twice)
// does the error message add which file is left where (e.g. "old copy kept as DIR/.NAME.old-PID").
// After success the .old copies are removed. Other files in DIR are never touched.
// Test hook: BMM_SYNTH_TEST_FAIL_INSTALL=k makes the k-th install rename (1-based) fail as if the
// system refused it, so that the roll-back can be tested (tests/test_cli_synth.cpp).
#include "common.hpp"
#include "filter_setup.hpp"
#include "limits.hpp"

#include "bmm/io/sequence.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/io/text.hpp"
#include "bmm/models/symmetry_group.hpp"
#include "bmm/experiments/synthetic.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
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
  std::string noise;                            // III-A noise law; empty: gaussian (paper_rotation_options)
  std::string outlier_fraction, outlier_scale;  // empty: the library's defaults (0.15, 5)
  std::string motion, step_deg, process_kappa;  // a moving object; empty: static
  std::string symmetry_group;                  // filter: flips from this group; empty: its 4-fold one
};

struct OutputFile {
  std::string name;
  std::string text;
};

using OrderedJson = nlohmann::ordered_json;

OrderedJson quaternion_json(const Quaternion& q) { return OrderedJson::array({q.w, q.x, q.y, q.z}); }
OrderedJson vector_json(const Eigen::Vector3d& v) { return OrderedJson::array({v.x(), v.y(), v.z()}); }

OrderedJson motion_json(const MotionOptions& motion) {
  OrderedJson m;
  m["kind"] = motion.kind == MotionKind::spin ? "spin" : "tumble";
  m["min_step_deg"] = motion.min_step_deg;
  m["max_step_deg"] = motion.max_step_deg;
  m["process_kappa"] = motion.process_kappa;
  return m;
}

std::vector<OutputFile> rotation_files(RotationObject object, const RotationExperimentOptions& o,
                                       const RotationExperiment& e, const std::string& group_name) {
  io::RotationSequence sequence;
  for (std::size_t t = 0; t < e.measurements.size(); ++t) {
    sequence.views.push_back(t);
    sequence.orientations.push_back(e.measurements[t]);
  }
  sequence.motions = e.motions;  // empty for a static object
  OrderedJson truth;
  truth["object"] = std::string(object_name(object));
  truth["seed"] = o.seed;
  truth["orientation"] = quaternion_json(e.truth);
  OrderedJson g;
  g["views"] = o.views;
  g["error_quantile_deg"] = o.error_quantile_deg;
  g["quantile_probability"] = o.quantile_probability;
  g["sigma_deg"] = e.sigma_deg;
  g["noise"] = o.noise == RotationNoise::heavy ? "heavy" : "gaussian";
  if (o.noise == RotationNoise::heavy) {
    g["outlier_fraction"] = o.outlier_fraction;
    g["outlier_scale"] = o.outlier_scale;
  }
  if (o.symmetry_group.empty()) {
    g["symmetry_axis"] = vector_json(safe_normalized(o.symmetry_axis));
    g["symmetry_folds"] = o.symmetry_folds;
  } else {
    g["symmetry_group"] = group_name;
    OrderedJson elements = OrderedJson::array();
    for (const Quaternion& s : o.symmetry_group) elements.push_back(quaternion_json(s));
    g["symmetry_rotations"] = std::move(elements);
  }
  g["flips"] = o.flips;
  g["late_flips"] = o.late_flips;
  g["late_views"] = o.late_views;
  const bool moving = o.motion.kind != MotionKind::none;
  if (moving) g["motion"] = motion_json(o.motion);
  truth["generator"] = std::move(g);
  OrderedJson measurements = OrderedJson::array();
  for (std::size_t t = 0; t < e.measurements.size(); ++t) {
    OrderedJson m;
    m["view"] = t;
    if (moving) {
      m["orientation"] = quaternion_json(e.truths[t]);
      m["step_deg"] = angular_distance_deg(e.motions[t], Quaternion{});
    }
    m["error_deg"] = angular_distance_deg(e.measurements[t], moving ? e.truths[t] : e.truth);
    m["noise_deg"] = e.noise_deg[t];
    m["noise_scale"] = e.noise_scale[t];
    m["flip_deg"] = e.flip_deg[t];
    if (!e.flip_element.empty()) m["flip_element"] = e.flip_element[t];
    measurements.push_back(std::move(m));
  }
  truth["measurements"] = std::move(measurements);
  std::vector<OutputFile> files = {{"sequence.csv", io::format_rotation_sequence_csv(sequence)},
                                   {"truth.json", io::format_json(truth.dump())}};
  if (moving) {
    io::RotationSequence truths;
    truths.views = sequence.views;
    truths.orientations = e.truths;
    files.push_back({"truth.csv", io::format_rotation_sequence_csv(truths)});
  }
  return files;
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
  g["symmetry_axis"] = vector_json(safe_normalized(o.symmetry_axis));
  g["concentration"] = o.concentration;
  g["min_training_separation_deg"] = o.min_training_separation_deg;
  g["probability_floor"] = o.probability_floor;
  if (o.motion.kind != MotionKind::none) g["motion"] = motion_json(o.motion);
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
    const bool moving = !seq.truths.empty();
    if (moving) {
      out.motions = seq.motions;
      for (std::size_t i = 0; i < seq.size(); ++i) {
        views[i]["orientation"] = quaternion_json(seq.truths[i]);
        views[i]["step_deg"] = angular_distance_deg(seq.motions[i], Quaternion{});
      }
    }
    const std::string name = sequence_file_name(s, e.sequences.size());
    files.push_back({name, io::format_view_sequence_csv(out)});
    OrderedJson entry;
    entry["file"] = name;
    if (moving) {
      io::RotationSequence truths;
      truths.views = out.views;
      truths.orientations = seq.truths;
      const std::string truth_name = name.substr(0, name.size() - 4) + "_truth.csv";  // seq_00_truth.csv
      files.push_back({truth_name, io::format_rotation_sequence_csv(truths)});
      entry["truth_file"] = truth_name;
    }
    entry["orientation"] = quaternion_json(seq.truth);
    entry["views"] = std::move(views);
    sequences.push_back(std::move(entry));
  }
  truth["sequences"] = std::move(sequences);
  files.push_back({"truth.json", io::format_json(truth.dump())});
  return files;
}

// The k of BMM_SYNTH_TEST_FAIL_INSTALL (0: none); see the file comment.
std::size_t injected_install_failure() {
  const char* v = std::getenv("BMM_SYNTH_TEST_FAIL_INSTALL");
  return v ? static_cast<std::size_t>(std::strtoull(v, nullptr, 10)) : 0;
}

// All files, or none (see the file comment): temporaries first, then installed with the old files
// kept aside until every new one is in place; any failure rolls back to the old state.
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
  const std::string pid = std::to_string(::getpid());
  struct Slot {
    fs::path target, temporary, backup;
    bool written = false, backed_up = false, installed = false;
  };
  std::vector<Slot> slots;
  for (const auto& f : files)
    slots.push_back({dir / f.name, dir / ("." + f.name + ".tmp-" + pid), dir / ("." + f.name + ".old-" + pid)});

  // Undo in reverse order; returns what could not be undone (empty if all was).
  const auto roll_back = [&]() -> std::string {
    std::string left;
    std::error_code e;
    for (auto it = slots.rbegin(); it != slots.rend(); ++it) {
      if (it->installed) {
        fs::remove(it->target, e);
        if (e) left += "; could not remove the new " + it->target.string() + " (" + e.message() + ")";
      }
      if (it->backed_up) {
        fs::rename(it->backup, it->target, e);
        if (e) left += "; old copy of " + it->target.string() + " kept as " + it->backup.string() + " (" + e.message() + ")";
      }
      if (it->written && !it->installed) fs::remove(it->temporary, e);
    }
    if (!created.empty() && left.empty()) fs::remove_all(created, e);
    return left;
  };
  try {
    for (const auto& s : slots)
      if (fs::is_directory(s.target, ec)) throw std::runtime_error(s.target.string() + ": is a directory (cannot replace it)");
    for (std::size_t i = 0; i < files.size(); ++i) {
      slots[i].written = true;  // possibly partly: removed on failure either way
      try {
        io::write_text_file(slots[i].temporary, files[i].text);
      } catch (const io::Error& e) {
        // Name the file the user asked for, with the system's reason.
        const std::string what = e.what();
        const auto reason = what.find(": cannot write");
        throw std::runtime_error(slots[i].target.string() + (reason == std::string::npos ? ": cannot write" : what.substr(reason)));
      }
    }
    const std::size_t fail_at = injected_install_failure();
    for (std::size_t i = 0; i < slots.size(); ++i) {
      Slot& s = slots[i];
      if (fs::exists(fs::symlink_status(s.target, ec))) {
        fs::rename(s.target, s.backup, ec);
        if (ec) throw std::runtime_error(s.target.string() + ": cannot move the old file aside (" + ec.message() + ")");
        s.backed_up = true;
      }
      if (i + 1 == fail_at) ec = std::make_error_code(std::errc::io_error);
      else fs::rename(s.temporary, s.target, ec);
      if (ec) throw std::runtime_error(s.target.string() + ": cannot write (" + ec.message() + ")");
      s.installed = true;
    }
  } catch (const std::exception& e) {
    const std::string left = roll_back();
    if (left.empty()) throw;
    throw std::runtime_error(e.what() + left);
  } catch (...) {
    roll_back();
    throw;
  }
  // Committed: the old copies are no longer needed (a failure to remove one leaves a hidden file only).
  for (const auto& s : slots)
    if (s.backed_up) fs::remove(s.backup, ec);
}

std::size_t count_flag(const std::string& text, std::string_view flag, std::uint64_t max) {
  const std::uint64_t n = parse_count(text, flag, max);
  if (n == 0) throw std::invalid_argument(std::string(flag) + ": must be >= 1");
  return static_cast<std::size_t>(n);
}

// --motion, --step-deg, --process-kappa (the last two need the first).
MotionOptions parse_motion(const SynthArgs& args) {
  MotionOptions m;
  if (args.motion.empty()) {
    for (const auto& [value, flag] : {std::pair{&args.step_deg, "--step-deg"}, std::pair{&args.process_kappa, "--process-kappa"}})
      if (!value->empty()) throw std::invalid_argument(std::string(flag) + " applies with --motion spin|tumble only");
    return m;
  }
  if (args.motion == "spin") m.kind = MotionKind::spin;
  else if (args.motion == "tumble") m.kind = MotionKind::tumble;
  else throw std::invalid_argument("--motion: '" + args.motion + "' is not one of spin, tumble");
  // The ranges are MotionOptions::validate's; checked after each flag so that the message names it.
  const auto check = [&](const std::string& flag) {
    if (const std::string e = m.validate(); !e.empty()) throw std::invalid_argument(flag + ": " + e);
  };
  if (!args.step_deg.empty()) {
    const std::vector<double> a = parse_numbers(args.step_deg, 2, "--step-deg");
    m.min_step_deg = a[0];
    m.max_step_deg = a[1];
    check("--step-deg " + args.step_deg);
  }
  if (!args.process_kappa.empty()) {
    m.process_kappa = parse_numbers(args.process_kappa, 1, "--process-kappa")[0];
    if (m.process_kappa == 0)
      throw std::invalid_argument("--process-kappa: 0 would be no process noise (leave the flag out); expected < 0");
    check("--process-kappa " + args.process_kappa);
  }
  return m;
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
    if (args.noise == "gaussian" || args.noise.empty()) o.noise = RotationNoise::gaussian;
    else if (args.noise == "heavy") o.noise = RotationNoise::heavy;
    else throw std::invalid_argument("--noise: '" + args.noise + "' is not one of gaussian, heavy");
    if (o.noise == RotationNoise::gaussian && !(args.outlier_fraction.empty() && args.outlier_scale.empty()))
      throw std::invalid_argument(std::string(args.outlier_fraction.empty() ? "--outlier-scale" : "--outlier-fraction") +
                                  " applies to --noise heavy only");
    if (!args.outlier_fraction.empty()) {
      o.outlier_fraction = parse_numbers(args.outlier_fraction, 1, "--outlier-fraction")[0];
      if (!(o.outlier_fraction >= 0 && o.outlier_fraction < 1))
        throw std::invalid_argument("--outlier-fraction: " + args.outlier_fraction + " must be in [0, 1)");
    }
    if (!args.outlier_scale.empty()) {
      o.outlier_scale = parse_numbers(args.outlier_scale, 1, "--outlier-scale")[0];
      if (!(o.outlier_scale >= 1 && o.outlier_scale <= 20))
        throw std::invalid_argument("--outlier-scale: " + args.outlier_scale + " must be in [1, 20]");
    }
    if (!args.views.empty()) o.views = count_flag(args.views, "--views", kMaxViews);
    o.motion = parse_motion(args);
    if (!args.symmetry_group.empty()) {
      if (*rotation_object != RotationObject::filter)
        throw std::invalid_argument("--symmetry-group applies to filter only (the symmetric object; " + args.object +
                                    " has a unique pose)");
      o.symmetry_group = with_context("--symmetry-group", [&] {
        return symmetry_group(args.symmetry_group, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
      });
      if (o.symmetry_group.size() < 2)
        throw std::invalid_argument("--symmetry-group " + args.symmetry_group + ": the trivial group has no flips "
                                    "(expected a group of order >= 2)");
    }
    // The late window only places the filter's flips; without flips it just has to fit.
    if (o.flips == 0) o.late_views = std::min(o.late_views, o.views);
    if (o.flips > 0 && o.views < o.late_views + (o.flips - o.late_flips))
      throw std::invalid_argument("--views " + std::to_string(o.views) + ": the filter needs at least " +
                                  std::to_string(o.late_views + o.flips - o.late_flips) + " views (" +
                                  std::to_string(o.late_flips) + " of its " + std::to_string(o.flips) +
                                  " flips fall in the last " + std::to_string(o.late_views) + " views, the others before them)");
    if (const std::string e = o.validate(); !e.empty())
      throw std::invalid_argument("--views " + std::to_string(o.views) + ": " + e);
    check_memory("synth", synth_memory({false, o.views, 1}));
    const RotationExperiment e = generate_rotation_experiment(o);
    files = rotation_files(*rotation_object, o, e, args.symmetry_group);
    summary["truth"] = quaternion_json(e.truth);
    summary["noise"] = o.noise == RotationNoise::heavy ? "heavy" : "gaussian";
    summary["sigma_deg"] = e.sigma_deg;
  } else if (args.object == "bunny" || args.object == "mug") {
    for (const auto& [value, flag] : {std::pair{&args.noise, "--noise"}, std::pair{&args.outlier_fraction, "--outlier-fraction"},
                                      std::pair{&args.outlier_scale, "--outlier-scale"}})
      if (!value->empty())
        throw std::invalid_argument(std::string(flag) + " applies to valve, control and filter only (" + args.object +
                                    " has view-classification outputs, not rotation noise)");
    if (!args.symmetry_group.empty())
      throw std::invalid_argument("--symmetry-group applies to filter only (the symmetric object; " + args.object +
                                  " is seen by a view classifier)");
    const ViewObject object = args.object == "bunny" ? ViewObject::bunny : ViewObject::mug;
    ViewExperimentOptions o = paper_view_options(object);
    o.seed = seed;
    if (!args.views.empty()) o.views = count_flag(args.views, "--views", kMaxViews);
    if (!args.sequences.empty()) o.sequences = count_flag(args.sequences, "--sequences", kMaxSequences);
    o.motion = parse_motion(args);
    check_memory("synth", synth_memory({true, o.views, o.sequences}));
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
  cmd->add_option("--seed", args->seed, "64-bit seed (default 0); the files depend only on (OBJECT, S, counts, noise)")
      ->type_name("S");
  cmd->add_option("--views", args->views,
                  "views per sequence (default 20, at most " + std::to_string(kMaxViews) +
                      "; filter: >= 11, its flips need the last ten and one earlier view)")
      ->type_name("N");
  cmd->add_option("--sequences", args->sequences,
                  "bunny/mug only: number of sequences (default 20, at most " + std::to_string(kMaxSequences) + ")")
      ->type_name("N");
  cmd->add_option("--noise", args->noise,
                  "valve/control/filter: the rotation-noise law, both calibrated so that 68% of the errors lie below "
                  "4.4 deg (valve, control) or 6.9 deg (filter): gaussian (default: isotropic Gaussian tangent "
                  "noise, no tail; the paper's data look like it, see bmm/experiments/synthetic.hpp), heavy (a pose "
                  "estimator with occlusions: a fraction E = 0.15 of the views has sigma x FACTOR = 5, 6-29 deg off at 4.4 deg)")
      ->type_name("LAW");
  cmd->add_option("--outlier-fraction", args->outlier_fraction,
                  "--noise heavy: E, the probability that a view is an outlier view, in [0, 1) (default 0.15)")
      ->type_name("E");
  cmd->add_option("--outlier-scale", args->outlier_scale,
                  "--noise heavy: FACTOR, the outlier views' sigma over the others', in [1, 20] (default 5)")
      ->type_name("FACTOR");
  cmd->add_option("--motion", args->motion,
                  "a moving object, x_t = n_t o u_t o x_{t-1}: spin (about one random axis) or tumble (a new random "
                  "axis each view); the sequences get the u_w,u_x,u_y,u_z columns and a truth per view (valve, control, "
                  "filter: truth.csv; bunny, mug: seq_XX_truth.csv per sequence)")
      ->type_name("spin|tumble");
  cmd->add_option("--step-deg", args->step_deg,
                  "--motion: the angle of u_t, uniform in [MIN, MAX] degrees (default 5,15)")
      ->type_name("MIN,MAX");
  cmd->add_option("--process-kappa", args->process_kappa,
                  "--motion: process noise n_t ~ Bingham K = KP (1,1,1), mode identity, < 0 (default: none)")
      ->type_name("KP");
  cmd->add_option("--symmetry-group", args->symmetry_group,
                  "filter only: its flips by a uniformly chosen non-identity element of C<n>, D<n>, T, O or I in the "
                  "standard frame (main axis z, second axis x; bmm/models/symmetry_group.hpp) instead of its 4-fold "
                  "group; truth.json lists the group's rotations and each view's flip_element")
      ->type_name("GROUP");
  cmd->footer("Files (docs/formats.md): valve/control/filter: sequence.csv, truth.json (with --motion also truth.csv); bunny/mug: directions.csv, "
              "seq_00.csv ..., truth.json (with --motion also seq_00_truth.csv ...). All or none: the files are written to temporaries, then installed with "
              "the old ones kept aside until all are in place; on an error DIR is left as it was. A JSON summary "
              "(files, truth) goes to stdout.");
  commands.push_back({cmd, [args] { run_synth(*args); }});
}

}  // namespace bmm::cli
