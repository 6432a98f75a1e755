// libFuzzer target: the strict number parsers and the JSON re-indenter the readers and the CLI share
// (bmm/io/text.hpp). parse_double accepts only finite numbers that are the whole field;
// parse_double_list throws io::Error or gives exactly `count` finite values; format_json throws
// io::Error or writes JSON that parses back to the same value.
#include "fuzz_support.hpp"

#include "bmm/io/text.hpp"

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  const std::string_view text = fuzz::as_text(data, size);

  const auto d = io::parse_double(text);
  if (d) fuzz_check(std::isfinite(d.value), "parse_double: finite");
  else (void)io::describe_parse_failure(d.status, text);
  const auto u = io::parse_uint64(text);
  if (u) fuzz_check(!text.empty() && text.find_first_not_of("0123456789") == std::string_view::npos, "parse_uint64: digits");
  (void)io::trim(text);

  const std::size_t count = 1 + (size % 5);
  try {
    const auto values = io::parse_double_list(text, count, "--list");
    fuzz_check(values.size() == count, "parse_double_list: count");
    for (const double v : values) fuzz_check(std::isfinite(v), "parse_double_list: finite");
  } catch (const std::invalid_argument&) {
  }

  std::string formatted;
  try {
    formatted = io::format_json(text);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  // Numbers are rewritten in %.17g (a round trip), so the re-indented text parses to the same value.
  const auto a = nlohmann::ordered_json::parse(text), b = nlohmann::ordered_json::parse(formatted);
  fuzz_check(a == b, "format_json: same JSON value");
  return 0;
}
