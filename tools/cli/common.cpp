#include "common.hpp"

#include "bmm/io/bingham_json.hpp"
#include "bmm/io/text.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <utility>

namespace bmm::cli {

int report_error(const std::string& command, std::string message) {
  // CLI11 and the library may put newlines in their messages, and a control byte quoted from a binary
  // file or a command-line argument must not reach the terminal (readers escape what they quote; this
  // is the net under them): whitespace becomes a space, other control bytes '?', bytes >= 0x80 \xHH,
  // so the line is printable ASCII whatever the input's encoding.
  constexpr std::size_t kMaxMessage = 1000;
  std::string line;
  line.reserve(std::min(message.size(), kMaxMessage) + 8);
  for (const char ch : message) {
    if (line.size() >= kMaxMessage) {
      line += "...";
      break;
    }
    const auto byte = static_cast<unsigned char>(ch);
    if (ch == '\n' || ch == '\r' || ch == '\t') {
      line += ' ';
    } else if (byte < 0x20 || byte == 0x7f) {
      line += '?';
    } else if (byte >= 0x80) {
      constexpr char kHex[] = "0123456789ABCDEF";
      line += "\\x";
      line += kHex[byte >> 4];
      line += kHex[byte & 0xf];
    } else {
      line += ch;
    }
  }
  message = std::move(line);
  std::cerr << (command.empty() ? "bmm" : "bmm " + command) << ": error: " << message << std::endl;
  return kExitError;
}

void require(const std::string& value, std::string_view what) {
  if (value.empty()) throw std::invalid_argument(std::string(what) + " is required");
}

std::vector<double> parse_numbers(const std::string& text, std::size_t count, std::string_view flag) {
  return io::parse_double_list(text, count, flag);
}

std::uint64_t parse_count(const std::string& text, std::string_view flag, std::uint64_t max) {
  const auto parsed = io::parse_uint64(io::trim(text));
  if (!parsed)
    throw std::invalid_argument(std::string(flag) + ": " +
                                io::describe_parse_failure(parsed.status, text, "a non-negative integer"));
  if (parsed.value > max)
    throw std::invalid_argument(std::string(flag) + ": " + text + " is too large (at most " + std::to_string(max) + ")");
  return parsed.value;
}

std::string format_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

Quaternion unit_quaternion(const std::vector<double>& v, const std::string& what) {
  const Quaternion q(v[0], v[1], v[2], v[3]);
  if (!is_unit(q))
    throw std::invalid_argument(what + ": (w, x, y, z) has norm " + format_number(q.norm()) +
                                "; expected a unit quaternion (within " + format_number(kUnitNormTolerance) + ")");
  return q.normalized();
}

io::ReadLimits input_limits() {
  io::ReadLimits limits;
  limits.max_bytes_name = kMaxInputBytesVariable;
  const char* value = std::getenv(kMaxInputBytesVariable);
  if (value == nullptr) return limits;
  const std::string text = value;
  const auto parsed = io::parse_uint64(text);
  if (!parsed)
    throw std::invalid_argument(std::string(kMaxInputBytesVariable) + ": " +
                                io::describe_parse_failure(parsed.status, text, "a number of bytes") +
                                " (expected 1 to " + std::to_string(kMaxInputBytesLimit) + ")");
  if (parsed.value < 1 || parsed.value > kMaxInputBytesLimit)
    throw std::invalid_argument(std::string(kMaxInputBytesVariable) + ": " + text + " is out of range (expected 1 to " +
                                std::to_string(kMaxInputBytesLimit) + " bytes)");
  limits.max_bytes = parsed.value;
  return limits;
}

Input read_input(const std::string& path) {
  const io::ReadLimits limits = input_limits();
  if (path != "-") return {io::read_text_file(path, limits), path};
  static bool stdin_used = false;
  if (stdin_used) throw std::invalid_argument("'-' (standard input) can be given only once");
  stdin_used = true;
  // read(2) on descriptor 0, not std::cin: bounded by the limit (std::cin is not used elsewhere).
  return {io::read_text_fd(0, "<stdin>", limits), "<stdin>"};
}

Bingham read_bingham(const std::string& path) {
  const Input input = read_input(path);
  return io::parse_bingham_json(input.text, input.source);
}

void check_stdin_once(std::initializer_list<std::string> paths) {
  int count = 0;
  for (const auto& p : paths) count += p == "-";
  if (count > 1) throw std::invalid_argument("'-' (standard input) can be given only once");
}

void write_stdout(std::string_view text) {
  std::cout.write(text.data(), static_cast<std::streamsize>(text.size()));
  std::cout.flush();
  if (!std::cout) throw std::runtime_error("cannot write to standard output");
}

void print_json(const nlohmann::ordered_json& j) { write_stdout(io::format_json(j.dump())); }

}  // namespace bmm::cli
