#pragma once
// A fresh temporary directory per test, removed with everything in it at scope exit, and reading a
// file whole.
#include <doctest/doctest.h>

#include <stdlib.h>  // mkdtemp

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>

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
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  /// The path of `name` in the directory.
  std::string file(const std::string& name) const { return (path / name).string(); }
  /// Writes `text` (bytes as given) to `name` in the directory; returns its path.
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name, std::ios::binary) << text;
    return file(name);
  }
};

/// The bytes of file `p` ("" if it cannot be read).
inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The first `max` bytes of file `p`; its whole size in `*size`.
inline std::string slurp(const fs::path& p, std::size_t max, std::size_t* size) {
  std::error_code ec;
  const auto bytes = fs::file_size(p, ec);
  *size = ec ? 0 : static_cast<std::size_t>(bytes);
  if (*size <= max) return slurp(p);
  std::ifstream in(p, std::ios::binary);
  std::string text(max, '\0');
  in.read(text.data(), static_cast<std::streamsize>(max));
  return text;
}

}  // namespace bmm::test
