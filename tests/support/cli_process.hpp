#pragma once
// Running the bmm tool as a separate process (posix_spawn) in a temporary directory, for the CLI tests,
// and the checks every CLI test makes of a run: success (exit 0, silent stderr) or the one-line error.
#include "bmm/kernels/quaternion.hpp"

#include "temp_dir.hpp"

#include <doctest/doctest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace bmm::test {

/// True in a sanitizer build (ASan, TSan), whose shadow memory and quarantine inflate every
/// process's resident set: peak-RSS bounds are not checked there.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif

namespace fs = std::filesystem;

struct Run {
  int status = -1;  // exit status, or -1 if the process did not exit normally
  int signal = 0;   // the signal that ended it (0: it exited)
  bool timed_out = false;      // killed (SIGKILL) after RunOptions::timeout_seconds
  bool killed_for_rss = false; // killed (SIGKILL) when its resident set passed RunOptions::kill_above_rss_kib
  long peak_rss_kib = 0;       // wait4()'s ru_maxrss of the child, KiB
  std::string out, err;
  std::size_t out_size = 0;  // bytes the run wrote to stdout (when captured: no stdout_path given)
  std::size_t err_size = 0;  // bytes the run wrote to stderr
  std::string out_path;
  double seconds = 0;        // wall time from the spawn to the child's end
};

/// Limits and environment of one run; the defaults run it as before (no time box, the test's environment).
struct RunOptions {
  double timeout_seconds = 0;          ///< > 0: SIGKILL the child after this long (Run::timed_out)
  long kill_above_rss_kib = 0;         ///< > 0: SIGKILL the child once its RSS exceeds this (polled)
  std::vector<std::string> env = {};   ///< "NAME=value" entries added to (or replacing) the environment
  std::vector<std::string> unset_env = {};  ///< names of variables of the test's environment not passed on
  int stdin_fd = -1;                   ///< >= 0: the child's stdin is this descriptor (not stdin_path)
  std::size_t capture_max = std::numeric_limits<std::size_t>::max();  ///< bytes kept in Run::out and ::err
};

/// The resident set of process `pid` in KiB from /proc/PID/statm (0 if it is gone).
inline long resident_kib(pid_t pid) {
  std::ifstream statm("/proc/" + std::to_string(pid) + "/statm");
  long size = 0, resident = 0;
  if (!(statm >> size >> resident)) return 0;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

// Runs `bmm args...` with stdin from `stdin_path`, stdout into `stdout_path` (default: a file in
// `dir`), stderr into a file in `dir`, within `options`' limits.
inline Run run_bmm(const TempDir& dir, const std::vector<std::string>& args, std::string stdout_path = "",
                   const std::string& stdin_path = "/dev/null", const RunOptions& options = {}) {
  REQUIRE_MESSAGE(std::string(BMM_CLI_PATH) != "", "the bmm tool was not built (BMM_BUILD_TOOLS=OFF)");
  static int counter = 0;
  ++counter;
  const bool capture_out = stdout_path.empty();
  if (capture_out) stdout_path = dir.file("stdout-" + std::to_string(counter));
  const std::string err_path = dir.file("stderr-" + std::to_string(counter));

  // A cross-built bmm runs under the build's emulator (qemu-user for aarch64 on x86-64), the way CTest
  // runs the test programs themselves.
#ifdef BMM_CLI_EMULATOR
  const char* program = BMM_CLI_EMULATOR;
  std::vector<std::string> argv_storage = {BMM_CLI_EMULATOR, BMM_CLI_PATH};
#else
  const char* program = BMM_CLI_PATH;
  std::vector<std::string> argv_storage = {BMM_CLI_PATH};
#endif
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (options.stdin_fd >= 0) posix_spawn_file_actions_adddup2(&actions, options.stdin_fd, 0);
  else posix_spawn_file_actions_addopen(&actions, 0, stdin_path.c_str(), O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  // The environment: the test's without options.unset_env, with options.env's entries added or
  // replacing those of the same name.
  std::vector<std::string> env_storage;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    const std::string name = entry.substr(0, entry.find('=') + 1);
    const bool replaced = std::any_of(options.env.begin(), options.env.end(),
                                      [&](const std::string& o) { return o.rfind(name, 0) == 0; });
    const bool unset = std::any_of(options.unset_env.begin(), options.unset_env.end(),
                                   [&](const std::string& u) { return u + "=" == name; });
    if (!replaced && !unset) env_storage.push_back(entry);
  }
  env_storage.insert(env_storage.end(), options.env.begin(), options.env.end());
  std::vector<char*> envp;
  for (auto& e : env_storage) envp.push_back(e.data());
  envp.push_back(nullptr);

  pid_t pid = 0;
  const auto start = std::chrono::steady_clock::now();
  const int spawned = posix_spawn(&pid, program, &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE_MESSAGE(spawned == 0, "posix_spawn " << program << " failed: " << spawned);

  Run r;
  int wstatus = 0;
  struct rusage usage {};
  if (options.timeout_seconds <= 0 && options.kill_above_rss_kib <= 0) {
    REQUIRE(wait4(pid, &wstatus, 0, &usage) == pid);
  } else {
    // Poll: sleep 1 ms, doubling to 20 ms, between checks of the time box and the resident set.
    const auto deadline = start + std::chrono::duration<double>(options.timeout_seconds);
    auto pause = std::chrono::milliseconds(1);
    for (;;) {
      const pid_t done = wait4(pid, &wstatus, WNOHANG, &usage);
      REQUIRE(done >= 0);
      if (done == pid) break;
      const bool late = options.timeout_seconds > 0 && std::chrono::steady_clock::now() > deadline;
      const bool fat = options.kill_above_rss_kib > 0 && resident_kib(pid) > options.kill_above_rss_kib;
      if (late || fat) {
        r.timed_out = late;
        r.killed_for_rss = fat && !late;
        kill(pid, SIGKILL);
        REQUIRE(wait4(pid, &wstatus, 0, &usage) == pid);
        break;
      }
      std::this_thread::sleep_for(pause);
      pause = std::min(pause * 2, std::chrono::milliseconds(20));
    }
  }

  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  r.signal = WIFSIGNALED(wstatus) ? WTERMSIG(wstatus) : 0;
  r.peak_rss_kib = usage.ru_maxrss;
  if (capture_out) r.out = slurp(stdout_path, options.capture_max, &r.out_size);
  r.err = slurp(err_path, options.capture_max, &r.err_size);
  r.out_path = stdout_path;
  return r;
}

/// "bmm arg1 arg2 ...", for test messages; arguments over 80 characters are cut (file contents, long lists).
inline std::string command_line(const std::vector<std::string>& args) {
  std::string s = "bmm";
  for (const auto& a : args) s += " " + (a.size() > 80 ? a.substr(0, 80) + "..." : a);
  return s;
}

/// A successful run: exit 0, nothing on stderr; returns stdout.
inline std::string bmm_ok(const TempDir& dir, const std::vector<std::string>& args) {
  const Run r = run_bmm(dir, args);
  INFO(command_line(args), "\nstderr: ", r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.empty());
  return r.out;
}

/// True if `text` is one printable line: no control bytes but the final '\n', no bytes >= 0x7f.
inline bool printable_line(const std::string& text) {
  for (std::size_t i = 0; i + 1 < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c >= 0x7f) return false;
  }
  return !text.empty() && text.back() == '\n';
}

/// A failed run: exit 2, nothing on stdout (no partial result), and on stderr exactly one short printable
/// line that starts with `prefix` ("bmm", or a command's "bmm fuse: error: "), says ": error: " and
/// contains every one of `words`. Short: a clear line, not a dump of the input (a binary or huge file).
/// stdout goes to `stdout_path` if given (e.g. /dev/full, where a failed write is the error).
inline Run check_fails(const TempDir& dir, const std::vector<std::string>& args, const std::string& prefix,
                       const std::vector<std::string>& words, const std::string& stdout_path = "") {
  const Run r = run_bmm(dir, args, stdout_path);
  INFO(command_line(args), "\nstdout (", r.out.size(), " bytes): ", r.out.substr(0, 200),
       "\nstderr: ", r.err.substr(0, 600));
  CHECK(r.status == 2);
  CHECK(r.out.empty());
  CHECK(r.err.rfind(prefix, 0) == 0);
  CHECK(r.err.find(": error: ") != std::string::npos);
  REQUIRE(!r.err.empty());
  CHECK(r.err.back() == '\n');
  CHECK(r.err.find('\n') == r.err.size() - 1);  // exactly one line
  CHECK(printable_line(r.err));
  CHECK(r.err.size() <= 600);
  for (const auto& w : words) CHECK_MESSAGE(r.err.find(w) != std::string::npos, "expected '" << w << "'");
  return r;
}

/// The fields of `text` between separators `sep` (a trailing separator ends the last field).
inline std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) parts.push_back(part);
  return parts;
}

/// A double with all 17 significant digits: the tool reads back the same bits.
inline std::string format17(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

/// A quaternion as a command-line value "w,x,y,z" (e.g. --truth), every digit kept.
inline std::string quaternion_arg(const bmm::Quaternion& q) {
  return format17(q.w) + "," + format17(q.x) + "," + format17(q.y) + "," + format17(q.z);
}

}  // namespace bmm::test
