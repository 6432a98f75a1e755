// What the bmm tool does with inputs that are not ordinary files: for every subcommand and
// every input it reads, a directory, a device (/dev/zero) and a file over the size limit
// (BMM_MAX_INPUT_BYTES) give the one-line error, exit 2 and nothing on stdout; a FIFO without a writer
// ends after the documented wait (10 s), one with a writer is read; standard input stops at the limit;
// JSON nested deeper than 64 levels and CSV headers of millions of commas are refused, the latter
// with a small peak RSS of the child (getrusage via wait4).
#include <doctest/doctest.h>
#include "cli_process.hpp"

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace {

using bmm::test::printable_line;
using bmm::test::slurp;
using bmm::test::TempDir;
namespace fs = std::filesystem;

struct Result {
  int status = -1;  // exit status; -1 if killed by a signal (or by the time box)
  std::string out, err;
  long max_rss_kb = 0;
  double seconds = 0;
};

// `bmm args...` with extra environment variables, stdin from `stdin_path` (or from the descriptor
// `stdin_fd` if >= 0), killed if it runs longer than `time_box`.
Result run(const TempDir& dir, const std::vector<std::string>& args, const std::vector<std::string>& env = {},
           const std::string& stdin_path = "/dev/null", int stdin_fd = -1,
           std::chrono::seconds time_box = std::chrono::seconds(120)) {
  static int counter = 0;
  ++counter;
  const std::string out_path = dir.file("out-" + std::to_string(counter)), err_path = dir.file("err-" + std::to_string(counter));
  std::vector<std::string> argv_storage = {BMM_CLI_PATH};
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_storage;
  for (char** e = environ; *e; ++e)
    if (std::string(*e).rfind("BMM_MAX_INPUT_BYTES=", 0) != 0) env_storage.emplace_back(*e);
  env_storage.insert(env_storage.end(), env.begin(), env.end());
  std::vector<char*> envp;
  for (auto& e : env_storage) envp.push_back(e.data());
  envp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (stdin_fd >= 0) posix_spawn_file_actions_adddup2(&actions, stdin_fd, 0);
  else posix_spawn_file_actions_addopen(&actions, 0, stdin_path.c_str(), O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const auto start = std::chrono::steady_clock::now();
  const int spawned = posix_spawn(&pid, BMM_CLI_PATH, &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(spawned == 0);
  int wstatus = 0;
  rusage usage{};
  for (;;) {
    const pid_t done = wait4(pid, &wstatus, WNOHANG, &usage);
    REQUIRE(done >= 0);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() - start > time_box) {
      kill(pid, SIGKILL);  // a hang: reported as a failed run
      REQUIRE(wait4(pid, &wstatus, 0, &usage) == pid);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  Result r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  r.out = slurp(out_path);
  r.err = slurp(err_path);
  r.max_rss_kb = usage.ru_maxrss;
  return r;
}

std::string joined(const std::vector<std::string>& args) {
  std::string s = "bmm";
  for (const auto& a : args) s.append(" ").append(a, 0, 80);
  return s;
}

// Exit 2, nothing on stdout, one printable line containing every one of `words`.
void check_error(const Result& r, const std::vector<std::string>& args, const std::vector<std::string>& words) {
  INFO(joined(args), "\nstderr: ", r.err.substr(0, 600), "\nstdout: ", r.out.substr(0, 200));
  CHECK(r.status == 2);
  CHECK(r.out.empty());
  CHECK(printable_line(r.err));
  CHECK(r.err.find('\n') == r.err.size() - 1);
  for (const auto& w : words) CHECK_MESSAGE(r.err.find(w) != std::string::npos, "expected '" << w << "'");
}

const std::string kIdentityV = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";
const std::string kBingham = R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + "}\n";
const std::string kSamples = "w,x,y,z\n1,0,0,0\n0.70710678118654757,0,0,0.70710678118654746\n0,1,0,0\n";
const std::string kSequence = "view,w,x,y,z\n0,1,0,0,0\n1,0.70710678118654757,0,0,0.70710678118654746\n";
const std::string kDirections = "x,y,z\n0,0,1\n1,0,0\n";
const std::string kViews = "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1\n0,1,0,0,0,0.25,0.75\n";
const std::string kErrors = "view,error_deg\n0,5\n1,3\n";
const std::string kTruth = R"({"orientation": [1, 0, 0, 0]})" "\n";
const std::string kConfig = R"({"particles": [100], "late_views": 1})" "\n";

// The good input files of the commands below, written into `dir`.
void write_good_files(const TempDir& dir) {
  dir.write("b.json", kBingham);
  dir.write("s.csv", kSamples);
  dir.write("seq.csv", kSequence);
  dir.write("dirs.csv", kDirections);
  dir.write("views.csv", kViews);
  dir.write("e.csv", kErrors);
  dir.write("truth.json", kTruth);
  dir.write("grid.json", kConfig);
}

// Every input slot of every subcommand that reads a file: "@X" is the input under test, "@name" a good
// file, "@out.png" an output that must not be left behind.
const std::vector<std::vector<std::string>>& slots() {
  static const std::vector<std::vector<std::string>> s = {
      {"fit", "@X"},
      {"sample", "@X", "-n", "3"},
      {"product", "@X", "@b.json"},
      {"product", "@b.json", "@X"},
      {"kl", "@X", "@b.json"},
      {"kl", "@b.json", "@X"},
      {"entropy", "@X"},
      {"fuse", "--model", "gaussian", "--particles", "100", "@X"},
      {"fuse", "--filter", "average", "@X"},
      {"fuse", "--model", "views", "--particles", "100", "--directions", "@X", "@views.csv"},
      {"fuse", "--model", "views", "--particles", "100", "--directions", "@dirs.csv", "@X"},
      {"sweep", "@X", "--truth", "1,0,0,0", "--config", "@grid.json"},
      {"sweep", "@seq.csv", "--truth-file", "@X", "--config", "@grid.json"},
      {"sweep", "@seq.csv", "--truth", "1,0,0,0", "--config", "@X"},
      {"egi", "@X", "-n", "100", "-o", "@out.png"},
      {"plot-errors", "@X", "-o", "@out.png"},
  };
  return s;
}

std::vector<std::string> expand(const TempDir& dir, const std::vector<std::string>& slot, const std::string& x) {
  std::vector<std::string> args;
  for (const auto& a : slot) args.push_back(a == "@X" ? x : a[0] == '@' ? dir.file(a.substr(1)) : a);
  return args;
}

}  // namespace

TEST_CASE("every input of every subcommand: a directory, a device, a file over BMM_MAX_INPUT_BYTES") {
  TempDir dir;
  write_good_files(dir);
  // With a directory "sequence.csv" inside: `bmm sweep DIR` reads DIR/sequence.csv (a `bmm synth` directory).
  fs::create_directories(dir.path / "a-directory" / "sequence.csv");
  // Every good file is under 4096 bytes; the bad one is one byte over.
  const std::string big = dir.write("big", std::string(4097, ' '));
  for (const auto& slot : slots()) {
    {
      const auto args = expand(dir, slot, dir.file("a-directory"));
      check_error(run(dir, args), args, {"a-directory", ": is a directory, expected a file"});
    }
    {
      const auto args = expand(dir, slot, "/dev/zero");
      check_error(run(dir, args), args, {"/dev/zero: is a device, expected a file"});
    }
    {
      const auto args = expand(dir, slot, big);
      check_error(run(dir, args, {"BMM_MAX_INPUT_BYTES=4096"}), args,
                  {big + ": larger than the input limit of 4096 bytes (BMM_MAX_INPUT_BYTES raises it)"});
    }
    CHECK_MESSAGE(!fs::exists(dir.path / "out.png"), joined(slot));
  }
}

TEST_CASE("BMM_MAX_INPUT_BYTES: a file at the limit is read, one byte over refused, bad values named") {
  TempDir dir;
  const std::string samples = dir.write("s.csv", kSamples);
  const std::string size = std::to_string(kSamples.size());
  const Result ok = run(dir, {"fit", samples}, {"BMM_MAX_INPUT_BYTES=" + size});
  INFO(ok.err);
  CHECK(ok.status == 0);
  CHECK(ok.err.empty());
  CHECK(ok.out.find("\"kappa\"") != std::string::npos);
  const std::string below = std::to_string(kSamples.size() - 1);
  check_error(run(dir, {"fit", samples}, {"BMM_MAX_INPUT_BYTES=" + below}), {"fit"},
              {"s.csv: larger than the input limit of " + below + " bytes (BMM_MAX_INPUT_BYTES raises it)"});
  for (const std::string bad : {"abc", "0", "-5", "1e6", "", " 100", "99999999999999999999999", "2000000000000"})
    check_error(run(dir, {"fit", samples}, {"BMM_MAX_INPUT_BYTES=" + bad}), {"fit", bad}, {"bmm fit: error: BMM_MAX_INPUT_BYTES: "});
}

TEST_CASE("standard input stops at the limit: a pipe, a file and /dev/zero redirected in") {
  TempDir dir;
  const std::vector<std::string> limit = {"BMM_MAX_INPUT_BYTES=1000"};
  check_error(run(dir, {"fit", "-"}, limit, "/dev/zero"), {"fit - < /dev/zero"},
              {"<stdin>: larger than the input limit of 1000 bytes (BMM_MAX_INPUT_BYTES raises it)"});
  const std::string file = dir.write("big.csv", kSamples + std::string(1000, '\n'));
  check_error(run(dir, {"fit", "-"}, limit, file), {"fit - < big.csv"}, {"<stdin>: larger than the input limit of 1000"});
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const std::string bytes(3000, 'x');  // within the pipe's buffer: written before the child starts
  REQUIRE(write(fds[1], bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size()));
  close(fds[1]);
  check_error(run(dir, {"sample", "-", "-n", "2"}, limit, "", fds[0]), {"sample - < pipe"},
              {"<stdin>: larger than the input limit of 1000"});
  close(fds[0]);
  // Under the limit, a pipe is read as usual.
  REQUIRE(pipe(fds) == 0);
  REQUIRE(write(fds[1], kSamples.data(), kSamples.size()) == static_cast<ssize_t>(kSamples.size()));
  close(fds[1]);
  const Result ok = run(dir, {"fit", "-"}, limit, "", fds[0]);
  close(fds[0]);
  CHECK(ok.status == 0);
  CHECK(ok.err.empty());
}

TEST_CASE("a FIFO: without a writer an error after the 10 s wait, with a writer it is read") {
  TempDir dir;
  const std::string fifo = dir.file("fifo");
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  // Ends at all (the time box, 120 s, is far above the documented 10 s wait: no speed is asserted).
  const Result r = run(dir, {"fit", fifo});
  check_error(r, {"fit", fifo}, {fifo + ": no writer (or no data) on the FIFO after 10 s"});

  std::thread writer([&] {
    std::ofstream out(fifo, std::ios::binary);  // opens once the child has opened its end
    out << kSamples;
  });
  const Result ok = run(dir, {"fit", fifo});
  writer.join();
  INFO(ok.err);
  CHECK(ok.status == 0);
  CHECK(ok.err.empty());
  CHECK(ok.out.find("\"kappa\"") != std::string::npos);
}

TEST_CASE("JSON nesting: 64 levels accepted, 65 and 100,000 refused, by every JSON input") {
  TempDir dir;
  write_good_files(dir);
  const auto nested = [](std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); };
  // Valid at depth 64 through an ignored field (Bingham, mixture): read.
  const std::string b64 = dir.write("b64.json", R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + R"(, "x": )" + nested(63) + "}");
  const std::string m64 = dir.write("m64.json", R"({"components": [{"weight": 1, "kappa": [-3, -2, -1], "V": )" +
                                                    kIdentityV + R"(, "x": )" + nested(61) + "}]}");
  for (const auto& args : std::vector<std::vector<std::string>>{{"entropy", b64}, {"sample", b64, "-n", "2"}, {"egi", m64, "-n", "100", "-o", dir.file("ok.png")}}) {
    const Result r = run(dir, args);
    INFO(joined(args), "\n", r.err);
    CHECK(r.status == 0);
    CHECK(r.err.empty());
  }
  const std::string b65 = dir.write("b65.json", R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + R"(, "x": )" + nested(64) + "}");
  const std::string m65 = dir.write("m65.json", R"({"components": [{"weight": 1, "kappa": [-3, -2, -1], "V": )" +
                                                    kIdentityV + R"(, "x": )" + nested(62) + "}]}");
  const std::string deep = dir.write("deep.json", std::string(100'000, '['));
  const std::string deep_field = dir.write("deepfield.json", R"({"components": [{"weight": 1, "kappa": [-3, -2, -1], "V": )" +
                                                                 kIdentityV + R"(, "x": )" + nested(50'000) + "}]}");
  const std::vector<std::vector<std::string>> json_slots = {
      {"sample", "@X", "-n", "2"}, {"entropy", "@X"}, {"product", "@b.json", "@X"}, {"kl", "@X", "@b.json"},
      {"egi", "@X", "-n", "100", "-o", "@out.png"},
      {"sweep", "@seq.csv", "--truth-file", "@X", "--config", "@grid.json"},
      {"sweep", "@seq.csv", "--truth", "1,0,0,0", "--config", "@X"},
      {"plot-errors", "@X", "-o", "@out.png"},
  };
  for (const auto& slot : json_slots) {
    for (const std::string& bad : {b65, m65, deep, deep_field}) {
      const auto args = expand(dir, slot, bad);
      // plot-errors reads a JSON file only if it starts with '{' (a truth.json); deep.json is CSV to it.
      if (slot[0] == "plot-errors" && bad == deep) continue;
      check_error(run(dir, args), args, {"JSON nested deeper than 64 levels at byte "});
    }
  }
  CHECK(!fs::exists(dir.path / "out.png"));
}

TEST_CASE("a header of 50 MB of commas is refused with a small peak RSS") {
  TempDir dir;
  write_good_files(dir);
  const std::string wide = dir.write("wide.csv", std::string(50'000'000, ',') + "\n");
  const std::vector<std::vector<std::string>> csv_slots = {
      {"fit", "@X"},
      {"fuse", "--model", "gaussian", "@X"},
      {"fuse", "--model", "views", "--directions", "@X", "@views.csv"},
      {"fuse", "--model", "views", "--directions", "@dirs.csv", "@X"},
      {"sweep", "@X", "--truth", "1,0,0,0"},
      {"plot-errors", "@X", "-o", "@out.png"},
  };
  for (const auto& slot : csv_slots) {
    const auto args = expand(dir, slot, wide);
    const Result r = run(dir, args);
    check_error(r, args, {"wide.csv:1: "});
    // The file is 50 MB and read whole (within the 1 GiB limit); a field per comma would be 800 MB.
    CHECK_MESSAGE(r.max_rss_kb < 200 * 1024, joined(args) << ": peak RSS " << r.max_rss_kb << " KB");
  }
}
