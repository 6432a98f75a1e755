#pragma once
// Running the bmm tool as a separate process (posix_spawn) in a temporary directory, for the CLI tests.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace bmm::test {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "bmm-test-XXXXXX").string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name, std::ios::binary) << text;
    return file(name);
  }
};

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Run {
  int status = -1;  // exit status, or -1 if the process did not exit normally
  std::string out, err;
  std::string out_path;
};

// Runs `bmm args...` with stdin from `stdin_path`, stdout into `stdout_path` (default: a file in
// `dir`), stderr into a file in `dir`.
inline Run run_bmm(const TempDir& dir, const std::vector<std::string>& args, std::string stdout_path = "",
            const std::string& stdin_path = "/dev/null") {
  REQUIRE_MESSAGE(std::string(BMM_CLI_PATH) != "", "the bmm tool was not built (BMM_BUILD_TOOLS=OFF)");
  static int counter = 0;
  ++counter;
  const bool capture_out = stdout_path.empty();
  if (capture_out) stdout_path = dir.file("stdout-" + std::to_string(counter));
  const std::string err_path = dir.file("stderr-" + std::to_string(counter));

  std::vector<std::string> argv_storage = {BMM_CLI_PATH};
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, stdin_path.c_str(), O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, BMM_CLI_PATH, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE_MESSAGE(spawned == 0, "posix_spawn " << BMM_CLI_PATH << " failed: " << spawned);
  int wstatus = 0;
  REQUIRE(waitpid(pid, &wstatus, 0) == pid);

  Run r;
  r.status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  if (capture_out) r.out = slurp(stdout_path);
  r.err = slurp(err_path);
  r.out_path = stdout_path;
  return r;
}

}  // namespace bmm::test
