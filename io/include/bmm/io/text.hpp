#pragma once
// Text helpers shared by the readers and the command-line tool: whole files, strict numbers
// (std::from_chars, the whole token must be the number) and JSON re-indentation.
#include "bmm/io/error.hpp"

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

/// The whole file as bytes. Throws io::Error "PATH: cannot open (No such file or directory)",
/// "PATH: is a directory", "PATH: read error".
std::string read_text_file(const std::filesystem::path& path);
/// Replaces the file with `text`. Throws io::Error "PATH: cannot write (...)".
void write_text_file(const std::filesystem::path& path, std::string_view text);

/// Re-indents JSON text for people: one object member per line (indent 2), arrays whose elements are
/// all scalars on one line, member order kept, numbers in their shortest round-trip form (so a
/// double written here reads back bit for bit). Ends with a newline. Throws io::Error on bad JSON.
std::string format_json(std::string_view json_text);

}  // namespace bmm::io
