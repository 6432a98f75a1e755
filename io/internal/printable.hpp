#pragma once
// Input text quoted in error messages: a binary file's bytes (NUL, escape sequences, invalid UTF-8)
// or a multi-megabyte field must not reach the user's terminal raw. Printable ASCII is kept, every
// other byte becomes \xHH, and text beyond `max_bytes` is cut with a note of its full length.
#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>

namespace bmm::detail {

inline std::string printable(std::string_view text, std::size_t max_bytes = 40) {
  std::string out;
  const std::size_t n = text.size() > max_bytes ? max_bytes : text.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      out += hex;
    }
  }
  if (n < text.size()) out += "... (" + std::to_string(text.size()) + " bytes)";
  return out;
}

}  // namespace bmm::detail
