// bmm sweep: the paper's parameter sweeps (sec. III-A, Tables I-III) over rotation sequences, ranked as
// in Table II (bmm/experiments/sweep.hpp), with the baselines of bmm/engine/baselines.hpp as extra rows.
//
// Inputs: each SEQUENCE is a rotation-sequence CSV (view,w,x,y,z) or a directory written by
// `bmm synth valve|control|filter --out-dir DIR` (DIR/sequence.csv). Truth: --truth W,X,Y,Z or
// --truth-file FILE (the "orientation" of a truth.json), given once for all sequences or once per
// sequence in their order; without either, each sequence's truth is truth.json beside it.
// Output: CSV (--csv) and/or Markdown (--markdown) files, written atomically (temporary + rename);
// without either, the Markdown table goes to stdout. A progress bar goes to stderr if it is a terminal.
//
// MPI: built with BMM_WITH_MPI and launched by mpirun (OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK in
// the environment), rank r runs the parametrizations i with i mod size = r and rank 0 gathers the
// metrics (MPI_Gatherv of doubles) and writes the table: the same bytes as one process with the same
// seed, because every (parametrization, sequence) pair is seeded by its grid indices alone.
#include "common.hpp"
#include "limits.hpp"

#include "bmm/experiments/sweep.hpp"
#include "bmm/io/sequence.hpp"
#include "bmm/io/text.hpp"

#include <unistd.h>

#ifdef BMM_WITH_MPI
#include <mpi.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace bmm::cli {
namespace {

namespace fs = std::filesystem;
constexpr std::uint64_t kMaxThreads = 1024;

struct SweepArgs {
  std::vector<std::string> sequences;
  std::vector<std::string> truth, truth_file;
  std::string config, table, seed = "0", threads, csv, markdown, top;
};

// The "orientation" of a truth.json written by `bmm synth valve|control|filter`.
Quaternion read_truth_file(const std::string& path) {
  const Input input = read_input(path);
  io::check_json_depth(input.text, input.source);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(input.text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for a literal like 1e400
    throw std::invalid_argument(input.source + ": not valid JSON (" + e.what() + ")");
  }
  if (j.is_object() && j.contains("sequences") && !j.contains("orientation"))
    throw std::invalid_argument(input.source + ": the truth of a view-classification experiment (bunny, mug); "
                                "bmm sweep fuses rotation sequences (valve, control, filter)");
  if (!j.is_object() || !j.contains("orientation") || !j["orientation"].is_array() || j["orientation"].size() != 4)
    throw std::invalid_argument(input.source + ": expected an object with \"orientation\": [w, x, y, z]");
  std::vector<double> v;
  for (const auto& x : j["orientation"]) {
    if (!x.is_number()) throw std::invalid_argument(input.source + ": \"orientation\" must hold 4 numbers");
    v.push_back(x.get<double>());
  }
  return unit_quaternion(v, input.source + ": \"orientation\"");
}

struct Setup {
  SweepGrid grid;
  SweepOptions options;
  std::vector<SweepSequence> sequences;
  std::size_t top = 0;
};

Setup parse_setup(const SweepArgs& args) {
  Setup s;
  if (args.sequences.empty())
    throw std::invalid_argument("SEQUENCE is required (rotation-sequence CSVs or `bmm synth` directories)");
  if (!args.truth.empty() && !args.truth_file.empty())
    throw std::invalid_argument("--truth and --truth-file exclude each other");
  const std::size_t n = args.sequences.size();
  const std::size_t given = args.truth.size() + args.truth_file.size();
  if (given != 0 && given != 1 && given != n)
    throw std::invalid_argument(std::string(args.truth.empty() ? "--truth-file" : "--truth") + " given " +
                                std::to_string(given) + " times for " + std::to_string(n) +
                                " sequences (expected once for all, or once per sequence)");
  int table = 0;
  if (!args.table.empty()) {
    if (args.table != "1" && args.table != "3")
      throw std::invalid_argument("--table: '" + args.table + "' is not 1 or 3 (Table I: p_G, Table III: p_G and p_S)");
    table = args.table == "1" ? 1 : 3;
  }
  s.grid = table == 3 ? table3_grid() : table1_grid();
  s.options.seed = parse_count(args.seed, "--seed");
  if (!args.threads.empty()) s.options.threads = static_cast<int>(parse_count(args.threads, "--threads", kMaxThreads));
  if (!args.top.empty()) s.top = static_cast<std::size_t>(parse_count(args.top, "--top"));
  for (const std::string& out : {args.csv, args.markdown})
    if (out == "-") throw std::invalid_argument("--csv/--markdown: '-' is not a file (without them the table goes to stdout)");
  for (const std::string& out : {args.csv, args.markdown}) {
    std::error_code ec;
    if (!out.empty() && fs::is_directory(out, ec))
      throw std::invalid_argument(out + ": is a directory (expected a file name for --csv/--markdown)");
  }
  if (!args.csv.empty() && args.csv == args.markdown)
    throw std::invalid_argument("--csv and --markdown name the same file " + args.csv);

  if (!args.config.empty()) {
    if (args.config == "-") throw std::invalid_argument("--config: '-' is not supported (give a file)");
    const Input input = read_input(args.config);
    int config_table = 0;
    s.grid = read_sweep_config(input.text, input.source, s.grid, &s.options, &config_table);
    if (config_table != 0 && table != 0 && config_table != table)
      throw std::invalid_argument("--table " + std::to_string(table) + " but " + input.source + " has \"table\": " +
                                  std::to_string(config_table));
  }

  for (std::size_t i = 0; i < n; ++i) {
    const std::string& arg = args.sequences[i];
    if (arg == "-") throw std::invalid_argument("SEQUENCE: '-' is not supported (every MPI rank reads the files)");
    std::error_code ec;
    const bool dir = fs::is_directory(arg, ec);
    const fs::path csv = dir ? fs::path(arg) / "sequence.csv" : fs::path(arg);
    SweepSequence seq;
    seq.name = arg;
    const Input input = read_input(csv.string());
    const io::RotationSequence r = io::parse_rotation_sequence_csv(input.text, input.source);
    seq.measurements = r.orientations;
    if (!args.truth.empty()) {
      const std::string& t = args.truth[args.truth.size() == 1 ? 0 : i];
      seq.truth = unit_quaternion(parse_numbers(t, 4, "--truth"), "--truth");
    } else if (!args.truth_file.empty()) {
      seq.truth = read_truth_file(args.truth_file[args.truth_file.size() == 1 ? 0 : i]);
    } else {
      const fs::path truth = csv.parent_path() / "truth.json";
      if (!fs::exists(truth, ec))
        throw std::invalid_argument(arg + ": no truth given and no " + truth.string() +
                                    " beside it (use --truth W,X,Y,Z or --truth-file FILE)");
      seq.truth = read_truth_file(truth.string());
    }
    s.sequences.push_back(std::move(seq));
  }
  if (const std::string e = s.options.validate(); !e.empty()) throw std::invalid_argument(e);
  return s;
}

// The grid's size against the documented maxima and the memory limit (limits.hpp), before the grid
// is expanded or anything runs.
void check_sweep_size(const Setup& s, const SweepArgs& args) {
  const std::string where = args.config.empty() ? "--table" : args.config;
  const double runs = parametrization_count(s.grid);
  const double pairs = runs * static_cast<double>(s.sequences.size());
  if (runs > static_cast<double>(kMaxSweepRuns))
    throw std::invalid_argument(where + ": the grid has " + format_number(runs) + " runs; at most " +
                                std::to_string(kMaxSweepRuns) + " (particles, n_max x product_weights and the baselines, "
                                "times the alphas, times kappa)");
  if (pairs > static_cast<double>(kMaxSweepPairs))
    throw std::invalid_argument(where + ": " + format_number(runs) + " runs x " + std::to_string(s.sequences.size()) +
                                " sequences = " + format_number(pairs) + " runs of a filter; at most " +
                                std::to_string(kMaxSweepPairs));
  if (s.options.map.samples > kMaxSweepMapSamples)
    throw std::invalid_argument(where + ": field \"map_samples\": " + std::to_string(s.options.map.samples) +
                                " is too large (at most " + std::to_string(kMaxSweepMapSamples) + ")");
  const bool histogram = s.grid.baselines && runs > 2;
  if (histogram && s.options.histogram.rotations > kMaxSweepGrid)
    throw std::invalid_argument(where + ": field \"histogram_rotations\": " + std::to_string(s.options.histogram.rotations) +
                                " is too large (at most " + std::to_string(kMaxSweepGrid) + ")");
  SweepSize size;
  size.runs = static_cast<std::uint64_t>(runs);
  size.sequences = s.sequences.size();
  std::size_t longest = 0;
  for (const auto& q : s.sequences) longest = std::max(longest, q.measurements.size());
  size.late_errors = std::min(s.options.late_views, longest);
  const bool models = !s.grid.kappa.empty() && !(s.grid.gaussian_alpha.empty() && s.grid.symmetric_alpha.empty());
  if (models && !s.grid.particles.empty())
    size.max_particles = *std::max_element(s.grid.particles.begin(), s.grid.particles.end());
  if (models && !s.grid.n_max.empty() && !s.grid.product_weights.empty())
    size.max_nmax = *std::max_element(s.grid.n_max.begin(), s.grid.n_max.end());
  size.components = s.grid.symmetric_alpha.empty() ? 2 : std::max<std::uint64_t>(2, static_cast<std::uint64_t>(s.grid.symmetry_folds) + 1);
  size.grid = histogram ? s.options.histogram.rotations : 0;
  size.map_samples = size.max_particles > 0 || size.max_nmax > 0 ? s.options.map.samples : 0;
  size.threads = s.options.threads;
  check_memory("sweep", sweep_memory(size));
}

// Temporary in the target's directory, then rename: a reader never sees a half-written table.
void write_atomically(const std::string& path, const std::string& text) {
  const fs::path target(path);
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw std::runtime_error(path + ": is a directory (cannot replace it)");
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const fs::path temporary = dir / ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()));
  try {
    io::write_text_file(temporary, text);
  } catch (const io::Error& e) {
    const std::string what = e.what();
    const auto reason = what.find(": cannot write");
    throw std::runtime_error(path + (reason == std::string::npos ? ": cannot write" : what.substr(reason)));
  }
  fs::rename(temporary, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw std::runtime_error(path + ": cannot write (" + ec.message() + ")");
  }
}

class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled), start_(std::chrono::steady_clock::now()) {}
  void update(std::size_t done, std::size_t total) {
    if (!enabled_) return;
    constexpr int kWidth = 40;
    const int filled = static_cast<int>(kWidth * done / (total ? total : 1));
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\rbmm sweep: [%s] %zu/%zu runs, %.0f s", bar.c_str(), done, total, seconds);
    if (done == total) std::fputc('\n', stderr);
    std::fflush(stderr);
  }

 private:
  bool enabled_;
  std::chrono::steady_clock::time_point start_;
};

// ---------------------------------------------------------------------------------------------------
// MPI (optional).

struct World {
  int rank = 0;
  int size = 1;
  bool mpi = false;
};

bool launched_by_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
}

World init_world() {
  World w;
#ifdef BMM_WITH_MPI
  if (launched_by_mpirun()) {
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) MPI_Init(nullptr, nullptr);
    MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &w.size);
    w.mpi = true;
  }
#else
  (void)launched_by_mpirun;
#endif
  return w;
}

void finalize_world(const World& w) {
#ifdef BMM_WITH_MPI
  if (w.mpi) MPI_Finalize();
#else
  (void)w;
#endif
}

// Rank 0 receives every rank's (index, metrics...) records; returns all metrics by grid index.
std::vector<SweepMetrics> gather(const World& w, std::size_t total, const std::vector<std::size_t>& mine,
                                 const std::vector<SweepMetrics>& metrics) {
  constexpr std::size_t kRecord = 1 + SweepMetrics::kDoubles;
  std::vector<double> send;
  for (std::size_t j = 0; j < mine.size(); ++j) {
    send.push_back(static_cast<double>(mine[j]));
    const auto d = metrics[j].to_doubles();
    send.insert(send.end(), d.begin(), d.end());
  }
  std::vector<double> received = send;
#ifdef BMM_WITH_MPI
  if (w.mpi) {
    int count = static_cast<int>(send.size());
    std::vector<int> counts(static_cast<std::size_t>(w.size)), displs(static_cast<std::size_t>(w.size));
    MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    int sum = 0;
    for (int r = 0; r < w.size; ++r) {
      displs[static_cast<std::size_t>(r)] = sum;
      sum += counts[static_cast<std::size_t>(r)];
    }
    received.assign(w.rank == 0 ? static_cast<std::size_t>(sum) : 0, 0.0);
    MPI_Gatherv(send.data(), count, MPI_DOUBLE, received.data(), counts.data(), displs.data(), MPI_DOUBLE, 0,
                MPI_COMM_WORLD);
  }
#else
  (void)w;
#endif
  std::vector<SweepMetrics> all(total);
  if (w.rank != 0) return all;
  std::vector<bool> seen(total, false);
  for (std::size_t k = 0; k + kRecord <= received.size(); k += kRecord) {
    const auto i = static_cast<std::size_t>(received[k]);
    all[i] = SweepMetrics::from_doubles(std::span(received).subspan(k + 1, SweepMetrics::kDoubles));
    seen[i] = true;
  }
  for (std::size_t i = 0; i < total; ++i)
    if (!seen[i]) throw std::logic_error("parametrization " + std::to_string(i) + " missing from the gathered results");
  return all;
}

// The lowest rank whose setup failed, or -1 if none did. Every rank must take part: a file missing on
// one node fails only there, and a rank that went on alone would wait in the gather for ever.
int first_failed_rank(const World& w, bool failed) {
#ifdef BMM_WITH_MPI
  if (w.mpi && w.size > 1) {
    int mine = failed ? w.rank : w.size, lowest = w.size;
    MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    return lowest == w.size ? -1 : lowest;
  }
#endif
  return failed ? w.rank : -1;
}

void run_sweep_command(const SweepArgs& args) {
  const World world = init_world();
  Setup setup;
  std::vector<Parametrization> grid;
  std::exception_ptr setup_error;
  try {
    setup = parse_setup(args);
    check_sweep_size(setup, args);
    grid = parametrizations(setup.grid);
  } catch (...) {
    setup_error = std::current_exception();
  }
  if (const int reporter = first_failed_rank(world, setup_error != nullptr); reporter >= 0) {
    if (!world.mpi || world.size == 1) {
      finalize_world(world);  // `mpirun -n 1`: MPI_Init was called, so MPI_Finalize must be too
      std::rethrow_exception(setup_error);
    }
    // One message, from the lowest failing rank (usually every rank fails alike), printed before any
    // rank exits: mpirun ends the job at the first non-zero exit, and the line could be lost.
    if (world.rank == reporter) {
      try {
        std::rethrow_exception(setup_error);
      } catch (const std::exception& e) {
        report_error("sweep", (world.rank == 0 ? "" : "rank " + std::to_string(world.rank) + ": ") + e.what());
      } catch (...) {
        report_error("sweep", "rank " + std::to_string(world.rank) + ": unknown error");
      }
    }
#ifdef BMM_WITH_MPI
    MPI_Barrier(MPI_COMM_WORLD);
#endif
    finalize_world(world);
    std::exit(kExitError);
  }
  try {
    std::vector<std::size_t> mine;
    for (std::size_t i = static_cast<std::size_t>(world.rank); i < grid.size(); i += static_cast<std::size_t>(world.size))
      mine.push_back(i);
    auto bar = std::make_shared<ProgressBar>(world.rank == 0 && ::isatty(2));
    setup.options.progress = [bar](std::size_t done, std::size_t total) { bar->update(done, total); };
    // A rank with no share (more ranks than parametrizations) runs nothing: an empty selection would
    // mean "the whole grid" to run_sweep.
    const std::vector<SweepMetrics> metrics =
        mine.empty() ? std::vector<SweepMetrics>{} : run_sweep(grid, mine, setup.sequences, setup.grid, setup.options);
    const std::vector<SweepMetrics> all = gather(world, grid.size(), mine, metrics);
    if (world.rank == 0) {
      const std::vector<SweepRow> rows = rank_rows(grid, all);
      if (!args.csv.empty()) write_atomically(args.csv, format_sweep_csv(rows));
      if (!args.markdown.empty()) write_atomically(args.markdown, format_sweep_markdown(rows, setup.top));
      if (args.csv.empty() && args.markdown.empty()) write_stdout(format_sweep_markdown(rows, setup.top));
    }
  } catch (const std::exception& e) {
#ifdef BMM_WITH_MPI
    if (world.mpi && world.size > 1) {
      // A failure on one rank would leave the others waiting in the gather: report and abort all.
      std::cerr << "bmm sweep: error: rank " << world.rank << ": " << e.what() << '\n';
      MPI_Abort(MPI_COMM_WORLD, 2);
    }
#endif
    finalize_world(world);
    throw;
  }
  finalize_world(world);
}

}  // namespace

void add_sweep_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sweep", "run the paper's parameter sweeps (Tables I, III) over rotation sequences, ranked as Table II");
  cmd->add_option("sequences", args->sequences,
                  "(required) rotation-sequence CSVs view,w,x,y,z, or `bmm synth` directories (DIR/sequence.csv)")
      ->type_name("SEQUENCE...");
  cmd->add_option("--truth", args->truth,
                  "the true orientation; once for all sequences or once per sequence (default: truth.json "
                  "beside each sequence)")
      ->type_name("W,X,Y,Z")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->add_option("--truth-file", args->truth_file,
                  "a truth.json of `bmm synth` (its \"orientation\"); once for all or once per sequence")
      ->type_name("FILE")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->add_option("--config", args->config,
                  "JSON grid config (docs/formats.md); every field optional, defaults from --table")
      ->type_name("GRID.json");
  cmd->add_option("--table", args->table, "the base grid: 1 = Table I, 72 p_G runs (default); 3 = Table III, 168 runs")
      ->type_name("1|3");
  cmd->add_option("--seed", args->seed,
                  "64-bit seed (default 0); each run's streams derive from (S, its grid index, sequence index)")
      ->type_name("S");
  cmd->add_option("--threads", args->threads, "threads; 0 = all cores (default), more than the cores: the cores; the table does not depend on it")
      ->type_name("T");
  cmd->add_option("--csv", args->csv, "write the ranked table as CSV (all rows) to FILE")->type_name("FILE");
  cmd->add_option("--markdown", args->markdown, "write the ranked table as Markdown to FILE")->type_name("FILE");
  cmd->add_option("--top", args->top, "Markdown: only the best N rows (default all; any N, more than the rows = all)")->type_name("N");
#ifdef BMM_WITH_MPI
  const std::string mpi = "This bmm is built with MPI: under mpirun the grid is split across the ranks and rank 0 "
                          "writes the same table as one process.";
#else
  const std::string mpi = "This bmm is built without MPI (install libopenmpi-dev and rebuild for mpirun).";
#endif
  cmd->footer("Without --csv/--markdown the Markdown table goes to stdout. " + mpi);
  commands.push_back({cmd, [args] { run_sweep_command(*args); }});
}

}  // namespace bmm::cli
