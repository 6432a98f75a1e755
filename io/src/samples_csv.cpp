#include "format_number.hpp"
#include "bmm/io/samples_csv.hpp"

#include "bmm/io/text.hpp"
#include "printable.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <ostream>
#include <string>
#include <stdexcept>

namespace bmm::io {
namespace {

constexpr std::array<std::string_view, 5> kColumnNames = {"w", "x", "y", "z", "weight"};
constexpr std::string_view kHeaderForm = "w,x,y,z or w,x,y,z,weight (any order)";

std::string format_double(double v) { return detail::format_number(v, 10); }

// Splits on ',' and trims each field; stops after max_fields + 1 fields (enough to tell that there are
// too many), so that a line of millions of commas costs no memory.
void split_fields(std::string_view line, std::vector<std::string_view>& fields, std::size_t max_fields) {
  fields.clear();
  for (std::size_t start = 0;;) {
    if (fields.size() > max_fields) return;
    const auto comma = line.find(',', start);
    fields.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return;
    start = comma + 1;
  }
}

// Reads one line (without its '\n', and without a trailing '\r') starting at `pos`; advances pos.
std::string_view next_line(std::string_view text, std::size_t& pos) {
  const auto newline = text.find('\n', pos);
  std::string_view line = text.substr(pos, newline == std::string_view::npos ? std::string_view::npos : newline - pos);
  pos = newline == std::string_view::npos ? text.size() : newline + 1;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

}  // namespace

SampleSet parse_samples_csv(std::string_view text, std::string_view source_view, const ReadLimits& limits) {
  const std::string source(source_view);
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 byte-order mark
  if (trim(text).empty()) throw Error(source + ": empty file (expected a header line " + std::string(kHeaderForm) + ")");

  std::size_t pos = 0;
  std::size_t line_number = 1;
  std::vector<std::string_view> fields;
  const auto at = [&](std::size_t line) { return source + ":" + std::to_string(line) + ": "; };

  // Header: column index of w, x, y, z, weight (-1 if absent).
  const std::string_view header_line = next_line(text, pos);
  if (trim(header_line).empty())
    throw Error(at(1) + "blank line where the header was expected (" + std::string(kHeaderForm) + ")");
  split_fields(header_line, fields, limits.max_csv_columns);
  if (fields.size() > limits.max_csv_columns)
    throw Error(at(1) + "header: more than " + std::to_string(limits.max_csv_columns) + " columns (the limit; expected " +
                std::string(kHeaderForm) + ")");
  std::array<int, 5> column{-1, -1, -1, -1, -1};
  for (std::size_t f = 0; f < fields.size(); ++f) {
    std::size_t c = 0;
    while (c < kColumnNames.size() && kColumnNames[c] != fields[f]) ++c;
    if (c == kColumnNames.size())
      throw Error(at(1) + "header: unknown column '" + detail::printable(fields[f]) + "' (expected " +
                  std::string(kHeaderForm) + ")");
    if (column[c] >= 0) throw Error(at(1) + "header: column \"" + std::string(kColumnNames[c]) + "\" appears twice");
    column[c] = static_cast<int>(f);
  }
  for (std::size_t c = 0; c < 4; ++c)
    if (column[c] < 0)
      throw Error(at(1) + "header: missing column \"" + std::string(kColumnNames[c]) + "\" (expected " +
                  std::string(kHeaderForm) + ")");
  const bool weighted = column[4] >= 0;
  const std::size_t n_fields = fields.size();
  std::string header_text;
  for (std::size_t f = 0; f < n_fields; ++f) {
    if (f) header_text += ',';
    header_text += fields[f];
  }

  SampleSet set;
  // The reserve is a guess from the byte count (a line is at least 8 bytes: "1,0,0,0\n").
  set.samples.reserve(text.size() / 32);
  std::size_t first_blank = 0;  // line number of the first blank line after the data, 0 if none yet
  std::array<double, 5> value{};
  while (pos < text.size()) {
    ++line_number;
    const std::string_view line = next_line(text, pos);
    if (trim(line).empty()) {
      if (first_blank == 0) first_blank = line_number;
      continue;
    }
    if (first_blank != 0)
      throw Error(at(first_blank) + "blank line inside the data (only trailing blank lines are allowed)");
    split_fields(line, fields, n_fields);
    if (fields.size() != n_fields)
      throw Error(at(line_number) + "expected " + std::to_string(n_fields) + " fields (" + header_text + "), got " +
                  std::to_string(fields.size() > n_fields ? csv_field_count(line) : fields.size()));
    for (std::size_t c = 0; c < (weighted ? 5u : 4u); ++c) {
      const std::string_view cell = fields[static_cast<std::size_t>(column[c])];
      const auto parsed = parse_double(cell);
      if (!parsed)
        throw Error(at(line_number) + "column \"" + std::string(kColumnNames[c]) + "\": " +
                    describe_parse_failure(parsed.status, cell));
      value[c] = parsed.value;
    }
    const Quaternion q{value[0], value[1], value[2], value[3]};
    const double norm = q.norm();
    if (!(std::abs(norm - 1) <= kUnitNormTolerance))
      throw Error(at(line_number) + "quaternion (w, x, y, z) has norm " + format_double(norm) +
                  " (expected a unit quaternion, |q| within 1e-6 of 1)");
    if (weighted && value[4] < 0)
      throw Error(at(line_number) + "column \"weight\": " + format_double(value[4]) + " is negative (weights must be >= 0)");
    set.samples.push_back(q);
    if (weighted) set.weights.push_back(value[4]);
  }
  if (set.samples.size() == 0) throw Error(source + ": no data rows after the header");
  return set;
}

SampleSet read_samples_csv(const std::filesystem::path& path, const ReadLimits& limits) {
  return parse_samples_csv(read_text_file(path, limits), path.string(), limits);
}

namespace {

void append_double(std::string& out, double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::general, 17);
  out.append(buffer, result.ptr);
}

void check_weights(QuaternionSpan<double> samples, std::span<const double> weights) {
  if (!weights.empty() && weights.size() != samples.size())
    throw std::invalid_argument("write_samples_csv: " + std::to_string(weights.size()) + " weights for " +
                                std::to_string(samples.size()) + " samples (expected one per sample, or none)");
}

// Formats samples [begin, end) into `out`.
void format_rows(QuaternionSpan<double> samples, std::span<const double> weights, std::size_t begin,
                 std::size_t end, std::string& out) {
  for (std::size_t i = begin; i < end; ++i) {
    const Quaternion q = samples[i];
    append_double(out, q.w);
    out += ',';
    append_double(out, q.x);
    out += ',';
    append_double(out, q.y);
    out += ',';
    append_double(out, q.z);
    if (!weights.empty()) {
      out += ',';
      append_double(out, weights[i]);
    }
    out += '\n';
  }
}

std::string_view header(std::span<const double> weights) { return weights.empty() ? "w,x,y,z\n" : "w,x,y,z,weight\n"; }

}  // namespace

void write_samples_csv(std::ostream& out, QuaternionSpan<double> samples, std::span<const double> weights) {
  check_weights(samples, weights);
  out << header(weights);
  // In chunks, so that a million samples do not need one 100 MB string.
  constexpr std::size_t kChunk = 4096;
  std::string buffer;
  for (std::size_t begin = 0; begin < samples.size(); begin += kChunk) {
    buffer.clear();
    format_rows(samples, weights, begin, std::min(samples.size(), begin + kChunk), buffer);
    out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  }
}

std::string format_samples_csv(QuaternionSpan<double> samples, std::span<const double> weights) {
  check_weights(samples, weights);
  std::string out(header(weights));
  format_rows(samples, weights, 0, samples.size(), out);
  return out;
}

void write_samples_csv(const std::filesystem::path& path, QuaternionSpan<double> samples,
                       std::span<const double> weights) {
  write_text_file(path, format_samples_csv(samples, weights));
}

}  // namespace bmm::io
