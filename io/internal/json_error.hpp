#pragma once
// The message of a failed nlohmann::json::parse, for the library's errors. Not only parse_error: a
// literal beyond the double range (1e400) is an out_of_range (id 406), which a reader that catches
// parse_error alone lets escape as a foreign exception (found by fuzz_sweep_config).
#include "printable.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace bmm::detail {

/// what() without nlohmann's bracketed tag ("[json.exception.parse_error.101] "), an overflowing
/// literal named as such, and quoted input made printable: nlohmann quotes the last token read, raw
/// bytes of a binary file or megabytes of a huge string.
inline std::string json_error_message(const nlohmann::json::exception& e) {
  std::string message = e.what();
  if (const auto tag_end = message.find("] "); message.rfind("[json.exception.", 0) == 0 && tag_end != std::string::npos)
    message.erase(0, tag_end + 2);
  if (e.id == 406) message = "number out of range (" + message + ")";
  return printable(message, 300);
}

}  // namespace bmm::detail
