#include "bmm/io/text.hpp"

#include "json_error.hpp"
#include "printable.hpp"

#include <nlohmann/json.hpp>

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

std::string read_text_file(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw Error(name + ": is a directory, expected a file");
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(name.c_str(), "rb"));
  if (!file) throw Error(name + ": cannot open (" + std::strerror(errno) + ")");
  std::string text;
  char buffer[1 << 16];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, file.get())) > 0) text.append(buffer, n);
  if (std::ferror(file.get())) throw Error(name + ": read error (" + std::strerror(errno) + ")");
  return text;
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

std::string format_json(std::string_view json_text) {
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
