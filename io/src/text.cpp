#include "bmm/io/text.hpp"

#include "json_error.hpp"
#include "printable.hpp"

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <system_error>

namespace bmm::io {

std::string_view trim(std::string_view text) {
  constexpr std::string_view kSpace = " \t\r\n";
  const auto first = text.find_first_not_of(kSpace);
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(kSpace);
  return text.substr(first, last - first + 1);
}

Parsed<double> parse_double(std::string_view text) {
  if (text.empty()) return {0, ParseStatus::empty};
  // from_chars rejects a leading '+', which other tools write; allow exactly one before a digit or '.'.
  if (text.size() > 1 && text[0] == '+' && (text[1] == '.' || (text[1] >= '0' && text[1] <= '9')))
    text.remove_prefix(1);
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec == std::errc::result_out_of_range && end == text.data() + text.size())
    return {0, ParseStatus::out_of_range};
  if (ec != std::errc{} || end != text.data() + text.size()) return {0, ParseStatus::invalid};
  if (!std::isfinite(value)) return {0, ParseStatus::not_finite};
  return {value, ParseStatus::ok};
}

Parsed<std::uint64_t> parse_uint64(std::string_view text) {
  if (text.empty()) return {0, ParseStatus::empty};
  // from_chars for integers accepts a leading '-' for signed types only; digits only, explicitly.
  if (text.find_first_not_of("0123456789") != std::string_view::npos) return {0, ParseStatus::invalid};
  std::uint64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec == std::errc::result_out_of_range) return {0, ParseStatus::out_of_range};
  if (ec != std::errc{} || end != text.data() + text.size()) return {0, ParseStatus::invalid};
  return {value, ParseStatus::ok};
}

std::string describe_parse_failure(ParseStatus status, std::string_view text, std::string_view expected) {
  std::string out;
  const auto append = [&out](std::initializer_list<std::string_view> parts) {
    for (const auto part : parts) out.append(part);
  };
  const std::string shown = detail::printable(text);  // a field of a binary or huge file, quoted safely
  switch (status) {
    case ParseStatus::empty: append({"empty value (expected ", expected, ")"}); break;
    case ParseStatus::out_of_range: append({"'", shown, "' is out of range"}); break;
    case ParseStatus::not_finite: append({"'", shown, "' is not finite (expected ", expected, ")"}); break;
    case ParseStatus::ok:
    case ParseStatus::invalid: append({"'", shown, "' is not ", expected}); break;
  }
  return out;
}

std::vector<double> parse_double_list(std::string_view text, std::size_t count, std::string_view label) {
  std::vector<std::string_view> items;
  for (std::size_t start = 0;;) {
    const auto comma = text.find(',', start);
    items.push_back(trim(text.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (items.size() != count)
    throw Error(std::string(label) + ": expected " + std::to_string(count) + " comma-separated numbers, got " +
                std::to_string(items.size()) + " in '" + detail::printable(text, 200) + "'");
  std::vector<double> values(count);
  for (std::size_t i = 0; i < count; ++i) {
    const auto parsed = parse_double(items[i]);
    if (!parsed)
      throw Error(std::string(label) + ": item " + std::to_string(i + 1) + ": " +
                  describe_parse_failure(parsed.status, items[i]));
    values[i] = parsed.value;
  }
  return values;
}

namespace {
struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
}  // namespace

namespace {

std::string limit_message(std::string_view source, const ReadLimits& limits) {
  return std::string(source) + ": larger than the input limit of " + std::to_string(limits.max_bytes) + " bytes (" +
         std::string(limits.max_bytes_name) + " raises it)";
}

std::string seconds_text(std::chrono::milliseconds wait) {
  const auto ms = wait.count();
  if (ms % 1000 == 0) return std::to_string(ms / 1000) + " s";
  return std::to_string(ms) + " ms";
}

struct FdCloser {
  int fd = -1;
  ~FdCloser() {
    if (fd >= 0) ::close(fd);
  }
};

// Reads `fd` to its end, refusing more than limits.max_bytes. The string doubles up to 64 MiB, then
// takes the whole limit in one step (pages untouched until written), so that the peak memory of a
// stream is at most the limit plus 64 MiB (the copy of one growth), whatever the input. `size_hint`
// (a regular file's size) is reserved up front.
std::string read_all(int fd, std::string_view source, const ReadLimits& limits, std::uint64_t size_hint) {
  std::string text;
  if (size_hint > 0) text.reserve(static_cast<std::size_t>(size_hint));
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n == 0) return text;
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error(std::string(source) + ": read error (" + std::strerror(errno) + ")");
    }
    const auto got = static_cast<std::uint64_t>(n);
    if (got > limits.max_bytes || text.size() > limits.max_bytes - got) throw Error(limit_message(source, limits));
    if (text.size() + got > text.capacity()) {
      constexpr std::uint64_t kDoublingEnd = std::uint64_t{64} << 20;
      const std::uint64_t doubled = std::max<std::uint64_t>(2 * std::uint64_t{text.capacity()}, text.size() + got);
      const std::uint64_t next = text.capacity() < kDoublingEnd ? doubled : limits.max_bytes;
      text.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(next, limits.max_bytes)));
    }
    text.append(buffer, static_cast<std::size_t>(n));
  }
}

}  // namespace

std::string read_text_file(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string name = path.string();
  // O_NONBLOCK: opening a FIFO for reading must not wait for a writer (the wait is poll's, below).
  FdCloser file{::open(name.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY)};
  if (file.fd < 0) {
    const int open_errno = errno;
    struct stat st {};
    // A socket cannot be opened (ENXIO): named as the device it is, not as a missing file.
    if (::stat(name.c_str(), &st) == 0 && S_ISSOCK(st.st_mode)) throw Error(name + ": is a device, expected a file");
    if (open_errno == EISDIR) throw Error(name + ": is a directory, expected a file");
    throw Error(name + ": cannot open (" + std::strerror(open_errno) + ")");
  }
  struct stat st {};
  if (::fstat(file.fd, &st) != 0) throw Error(name + ": cannot open (" + std::strerror(errno) + ")");
  if (S_ISDIR(st.st_mode)) throw Error(name + ": is a directory, expected a file");
  if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) || S_ISSOCK(st.st_mode))
    throw Error(name + ": is a device, expected a file");
  std::uint64_t size_hint = 0;
  if (S_ISREG(st.st_mode)) {
    if (static_cast<std::uint64_t>(st.st_size) > limits.max_bytes) throw Error(limit_message(name, limits));
    size_hint = static_cast<std::uint64_t>(st.st_size);
  } else if (S_ISFIFO(st.st_mode)) {
    // Without a writer a FIFO reports nothing (no POLLHUP until one has opened and closed it): wait for
    // data or a writer's end at most fifo_wait, then read it as a blocking stream.
    pollfd p{file.fd, POLLIN, 0};
    const auto deadline = std::chrono::steady_clock::now() + limits.fifo_wait;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      const int ready = ::poll(&p, 1, static_cast<int>(std::clamp<std::int64_t>(left.count(), 0, INT32_MAX)));
      if (ready > 0) break;
      if (ready < 0 && errno != EINTR) throw Error(name + ": read error (" + std::strerror(errno) + ")");
      if (ready == 0) throw Error(name + ": no writer (or no data) on the FIFO after " + seconds_text(limits.fifo_wait));
    }
  }
  // Blocking reads from here on (a FIFO's writer may be slow; it has shown up).
  const int flags = ::fcntl(file.fd, F_GETFL);
  if (flags >= 0) (void)::fcntl(file.fd, F_SETFL, flags & ~O_NONBLOCK);
  return read_all(file.fd, name, limits, size_hint);
}

std::string read_text_fd(int fd, std::string_view source, const ReadLimits& limits) {
  struct stat st {};
  std::uint64_t size_hint = 0;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) {
    const auto offset = ::lseek(fd, 0, SEEK_CUR);
    const std::uint64_t left = offset >= 0 && st.st_size > offset ? static_cast<std::uint64_t>(st.st_size - offset) : 0;
    if (left > limits.max_bytes) throw Error(limit_message(source, limits));
    size_hint = left;
  }
  return read_all(fd, source, limits, size_hint);
}

void check_json_depth(std::string_view json_text, std::string_view source, std::size_t max_depth) {
  std::size_t depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < json_text.size(); ++i) {
    const char c = json_text[i];
    if (in_string) {
      if (c == '\\') ++i;  // the escaped character cannot end the string
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth)
        throw Error(std::string(source) + ": JSON nested deeper than " + std::to_string(max_depth) + " levels at byte " +
                    std::to_string(i + 1));
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

std::size_t csv_field_count(std::string_view line) {
  return static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1;
}

void write_text_file(const std::filesystem::path& path, std::string_view text) {
  const std::string name = path.string();
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(name.c_str(), "wb"));
  if (!file) throw Error(name + ": cannot write (" + std::strerror(errno) + ")");
  const bool written = std::fwrite(text.data(), 1, text.size(), file.get()) == text.size();
  // fclose flushes: its failure (disk full) is a write failure too.
  if (!written || std::fclose(file.release()) != 0)
    throw Error(name + ": cannot write (" + std::strerror(errno) + ")");
}

namespace {

using Json = nlohmann::ordered_json;

bool is_scalar(const Json& j) { return !j.is_object() && !j.is_array(); }

// Floating-point numbers with 17 significant digits (the CLI contract: full double precision; 17
// digits always round-trip), kept recognizably floating (a '.' or an exponent). Everything else as
// nlohmann writes it.
std::string dump_scalar(const Json& j) {
  if (!j.is_number_float() || !std::isfinite(j.get<double>())) return j.dump();
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", j.get<double>());
  std::string text = buffer;
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
}

void format_value(const Json& j, int indent, std::string& out) {
  const std::string inner(static_cast<std::size_t>(indent + 2), ' ');
  if (j.is_object() && !j.empty()) {
    out += "{\n";
    bool first = true;
    for (const auto& [key, value] : j.items()) {
      if (!first) out += ",\n";
      first = false;
      out += inner;
      out += Json(key).dump();
      out += ": ";
      format_value(value, indent + 2, out);
    }
    out += '\n';
    out.append(static_cast<std::size_t>(indent), ' ');
    out += '}';
  } else if (j.is_array() && !j.empty()) {
    bool all_scalar = true;
    for (const auto& e : j) all_scalar = all_scalar && is_scalar(e);
    if (all_scalar) {
      out += "[";
      for (std::size_t i = 0; i < j.size(); ++i) {
        if (i) out += ", ";
        out += dump_scalar(j[i]);
      }
      out += "]";
    } else {
      out += "[\n";
      for (std::size_t i = 0; i < j.size(); ++i) {
        if (i) out += ",\n";
        out += inner;
        format_value(j[i], indent + 2, out);
      }
      out += '\n';
      out.append(static_cast<std::size_t>(indent), ' ');
      out += ']';
    }
  } else {
    out += is_scalar(j) ? dump_scalar(j) : j.dump();  // scalars, {} and []
  }
}

}  // namespace

std::string format_json(std::string_view json_text, std::size_t max_depth) {
  check_json_depth(json_text, "format_json", max_depth);  // format_value recurses once per level
  Json j;
  try {
    j = Json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    // Not only parse_error: a literal beyond the double range (1e400) is an out_of_range (406).
    throw Error(std::string("format_json: ") + detail::json_error_message(e));
  }
  std::string out;
  format_value(j, 0, out);
  out += "\n";
  return out;
}

}  // namespace bmm::io
