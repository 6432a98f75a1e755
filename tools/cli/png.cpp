// PNG encoding (cairo) and atomic file writing (see png.hpp).
#include "png.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace bmm::cli {
namespace {

// Into a temporary file beside `path`, then renamed onto it.
void write_file_atomically(const std::string& path, const std::string& bytes) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw std::runtime_error(path + ": is a directory (cannot replace it)");
  // Built by appends: GCC 12 warns (-Wrestrict, a false positive) on "." + std::string.
  std::string name = ".";
  name += target.filename().string();
  name += ".tmp-";
  name += std::to_string(::getpid());
  const fs::path temporary = target.parent_path() / name;
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write (cannot create a file in its directory)");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      fs::remove(temporary, ec);
      throw std::runtime_error(path + ": cannot write (write failed)");
    }
  }
  fs::rename(temporary, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw std::runtime_error(path + ": cannot write (" + ec.message() + ")");
  }
}

}  // namespace

void write_png(const std::string& path, const Canvas& canvas) {
  std::string bytes;
  try {
    bytes = canvas.encode_png();
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": cannot write (" + e.what() + ")");
  }
  write_file_atomically(path, bytes);
}

}  // namespace bmm::cli
