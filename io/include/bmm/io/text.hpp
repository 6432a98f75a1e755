#pragma once
// Text helpers shared by the readers and the command-line tool: whole files, strict numbers
// (std::from_chars, the whole token must be the number) and JSON re-indentation.
#include "bmm/io/error.hpp"

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace bmm::io {

/// Why a strict parse failed (or `ok`).
enum class ParseStatus {
  ok,
  empty,         ///< nothing but whitespace
  invalid,       ///< not (entirely) a number of the expected kind
  out_of_range,  ///< a number, but not representable (1e400, 1e-400, 2^64)
  not_finite,    ///< "nan", "inf", "infinity" (std::from_chars accepts them; we do not)
};

template <class T>
struct Parsed {
  T value{};
  ParseStatus status = ParseStatus::ok;
  explicit operator bool() const { return status == ParseStatus::ok; }
};

/// Spaces, tabs, CR and LF removed from both ends.
std::string_view trim(std::string_view text);

/// A finite double, the whole of `text` (no surrounding whitespace; one leading '+' allowed).
Parsed<double> parse_double(std::string_view text);
/// A non-negative decimal integer that fits in 64 bits, the whole of `text` (digits only).
Parsed<std::uint64_t> parse_uint64(std::string_view text);

/// "'abc' is not a number" and the like, for `status` != ok; `expected` names the kind
/// ("a number", "a non-negative integer").
std::string describe_parse_failure(ParseStatus status, std::string_view text,
                                   std::string_view expected = "a number");

/// Exactly `count` comma-separated finite doubles (items trimmed). Throws io::Error starting with
/// `label`: "--kappa: expected 3 comma-separated numbers, got 2", "--kappa: item 2: 'x' is not a number".
std::vector<double> parse_double_list(std::string_view text, std::size_t count, std::string_view label);

/// Bounds on what a reader accepts, so that no input (a huge or endless file, a device, a FIFO
/// without a writer, deeply nested JSON, a line of millions of commas) can exhaust memory, the stack
/// or time. Every read_* function of the io layer takes one (defaulted), and so do the parse_*
/// functions for the parts that apply to text (JSON depth, CSV columns).
struct ReadLimits {
  /// Largest input in bytes; a larger one is refused without reading past the limit (memory stays
  /// within it). 1 GiB.
  std::uint64_t max_bytes = std::uint64_t{1} << 30;
  /// Deepest JSON nesting (arrays and objects) accepted, checked by a linear scan before parsing.
  std::size_t max_json_depth = 64;
  /// Most fields on one CSV line (header or data), counted before a line is split.
  std::size_t max_csv_columns = 4096;
  /// How long reading a FIFO waits for a writer (or its first bytes) before giving up.
  std::chrono::milliseconds fifo_wait{10'000};
  /// What raises max_bytes, named in the over-limit message (the CLI: its environment variable).
  std::string_view max_bytes_name = "ReadLimits::max_bytes";
};

/// The whole file as bytes, at most `limits.max_bytes` of them. Regular files and FIFOs are read;
/// a FIFO is opened without blocking and waits at most `limits.fifo_wait` for a writer's first
/// bytes (or its end), then is read as a stream to its end. Throws io::Error:
/// "PATH: cannot open (No such file or directory)", "PATH: is a directory, expected a file",
/// "PATH: is a device, expected a file" (character and block devices, sockets),
/// "PATH: larger than the input limit of N bytes (ReadLimits::max_bytes raises it)",
/// "PATH: no writer (or no data) on the FIFO after 10 s", "PATH: read error (...)".
std::string read_text_file(const std::filesystem::path& path, const ReadLimits& limits = {});
/// All of an open descriptor (standard input: 0) to its end, at most `limits.max_bytes` bytes, which
/// `source` names in the messages. Any kind of descriptor (a pipe, a file, a terminal, /dev/zero);
/// reads block as the descriptor does (no FIFO wait). Same over-limit and read-error messages.
std::string read_text_fd(int fd, std::string_view source, const ReadLimits& limits = {});

/// Throws io::Error "SOURCE: JSON nested deeper than 64 levels at byte N" (N counted from 1, the
/// '[' or '{' that opens level 65) if `json_text` nests arrays and objects deeper than
/// `max_depth`. A linear scan that skips strings (escapes included); it does not validate the JSON.
void check_json_depth(std::string_view json_text, std::string_view source, std::size_t max_depth = ReadLimits{}.max_json_depth);

/// The number of comma-separated fields of a CSV line (its commas + 1), without splitting it.
std::size_t csv_field_count(std::string_view line);

/// Replaces the file with `text`. Throws io::Error "PATH: cannot write (...)".
void write_text_file(const std::filesystem::path& path, std::string_view text);

/// Re-indents JSON text for people: one object member per line (indent 2), arrays whose elements are
/// all scalars on one line, member order kept, numbers in their shortest round-trip form (so a
/// double written here reads back bit for bit). Ends with a newline. Throws io::Error on bad JSON
/// and on JSON nested deeper than `max_depth` (check_json_depth).
std::string format_json(std::string_view json_text, std::size_t max_depth = ReadLimits{}.max_json_depth);

}  // namespace bmm::io
