#include "bmm/io/sequence.hpp"

#include "bmm/io/text.hpp"
#include "format_number.hpp"
#include "printable.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <ostream>
#include <stdexcept>
#include <string>
#include <utility>

namespace bmm::io {
namespace {

constexpr std::array<std::string_view, 5> kRotationColumns = {"view", "w", "x", "y", "z"};
constexpr std::array<std::string_view, 5> kViewColumns = {"view", "cam_w", "cam_x", "cam_y", "cam_z"};
constexpr std::array<std::string_view, 3> kDirectionColumns = {"x", "y", "z"};
constexpr std::array<std::string_view, 4> kQuaternionColumns = {"w", "x", "y", "z"};
constexpr std::array<std::string_view, 4> kMotionColumns = {"u_w", "u_x", "u_y", "u_z"};

std::string format_double(double v) { return detail::format_number(v, 10); }

std::string in_quotes(std::string_view name) {
  std::string out = "\"";  // appended piecewise: "\"" + std::string trips GCC 12's -Wrestrict false positive
  out += name;
  out += '"';
  return out;
}

std::string join(std::span<const std::string> names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) out += ',';
    out += names[i];
  }
  return out;
}

// Column names of the view sequence with D probability columns; the header form for messages.
std::vector<std::string> view_columns(std::size_t D) {
  std::vector<std::string> names(kViewColumns.begin(), kViewColumns.end());
  for (std::size_t d = 0; d < D; ++d) names.push_back("p_" + std::to_string(d));
  return names;
}

// --- rules shared by the readers and the writers: "" if fine, else what is wrong -----------------

std::string check_unit_quaternion(const Quaternion& q, std::string_view what) {
  const double norm = q.norm();
  if (std::abs(norm - 1) <= kUnitNormTolerance) return {};  // false for NaN
  return std::string(what) + " has norm " + format_double(norm) +
         " (expected a unit quaternion, |q| within 1e-6 of 1)";
}

std::string check_probability_sum(double sum) {
  if (std::abs(sum - 1) <= kSequenceProbabilitySumTolerance) return {};
  return "probabilities sum to " + format_double(sum) + " (expected 1 within 1e-6)";
}

std::string check_direction(const Eigen::Vector3d& d) {
  const double norm = d.norm();
  if (std::abs(norm - 1) <= kDirectionNormTolerance) return {};
  return "direction has norm " + format_double(norm) + " (expected a unit vector, |d| within 1e-6 of 1)";
}

std::string check_increasing(bool first, std::uint64_t previous, std::uint64_t view) {
  if (first || view > previous) return {};
  return std::to_string(view) + " does not follow " + std::to_string(previous) +
         " (view numbers must increase strictly)";
}

// --- a strict line-by-line CSV reader --------------------------------------------------------------

/// Where a header's columns are: the optional motion columns u_w, u_x, u_y, u_z (found by name,
/// anywhere) and the fixed columns (the rest, in order).
struct HeaderLayout {
  std::vector<std::string> row_names;  // every column, in file order: what a data row must have
  std::vector<std::size_t> fixed;      // fixed[k]: the file column of the k-th fixed column
  bool has_motion = false;
  std::array<std::size_t, 4> motion{};  // the file columns of u_w, u_x, u_y, u_z
};

class CsvReader {
 public:
  CsvReader(std::string_view text, std::string_view source, std::string header_form, const ReadLimits& limits)
      : text_(text), source_(source), header_form_(std::move(header_form)), max_columns_(limits.max_csv_columns) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") text_.remove_prefix(3);  // UTF-8 byte-order mark
    if (trim(text_).empty()) throw Error(source_ + ": empty file (expected a header line " + header_form_ + ")");
  }

  std::string at(std::size_t line) const { return source_ + ":" + std::to_string(line) + ": "; }
  std::string at() const { return at(line_number_); }
  const std::string& source() const { return source_; }
  const std::string& header_form() const { return header_form_; }
  void set_header_form(std::string form) { header_form_ = std::move(form); }

  /// The header's fields (line 1).
  const std::vector<std::string_view>& header() {
    const std::string_view line = next_line();
    line_number_ = 1;
    if (trim(line).empty()) throw Error(at() + "blank line where the header was expected (" + header_form_ + ")");
    split(line, max_columns_);
    if (fields_.size() > max_columns_)
      throw Error(at() + "header: more than " + std::to_string(max_columns_) + " columns (the limit; expected " +
                  header_form_ + ")");
    return fields_;
  }

  /// Reads the header and checks that its fields are exactly `names` (in order).
  void expect_header(std::span<const std::string> names) {
    header();
    check_header(names);
  }

  /// Checks the header already read against `names`.
  void check_header(std::span<const std::string> names) const {
    std::vector<std::size_t> all(fields_.size());
    for (std::size_t c = 0; c < all.size(); ++c) all[c] = c;
    check_fixed(names, all);
  }

  /// Splits the header already read into the motion columns (all four or none, each at most once)
  /// and the others, the fixed columns (checked by check_fixed).
  HeaderLayout motion_layout() const {
    HeaderLayout layout;
    std::array<std::size_t, 4> found{};
    std::array<bool, 4> seen{};
    for (std::size_t c = 0; c < fields_.size(); ++c) {
      layout.row_names.emplace_back(fields_[c]);
      const auto m = std::find(kMotionColumns.begin(), kMotionColumns.end(), fields_[c]);
      if (m == kMotionColumns.end()) {
        layout.fixed.push_back(c);
        continue;
      }
      const auto k = static_cast<std::size_t>(m - kMotionColumns.begin());
      if (seen[k])
        throw Error(at() + "header: column " + in_quotes(*m) + " appears twice (columns " + std::to_string(found[k] + 1) +
                    " and " + std::to_string(c + 1) + ")");
      seen[k] = true;
      found[k] = c;
    }
    const auto present = static_cast<std::size_t>(std::count(seen.begin(), seen.end(), true));
    if (present != 0 && present != 4) {
      std::string missing;
      for (std::size_t k = 0; k < 4; ++k)
        if (!seen[k]) {
          if (!missing.empty()) missing += ',';
          missing += in_quotes(kMotionColumns[k]);
        }
      throw Error(at() + "header: motion column" + (present == 3 ? " " : "s ") + missing +
                  " missing (the motion u_w,u_x,u_y,u_z comes as all four columns or none)");
    }
    layout.has_motion = present == 4;
    layout.motion = found;
    return layout;
  }

  /// Checks the fixed columns of `layout` against `names`.
  void check_fixed(std::span<const std::string> names, const HeaderLayout& layout) const {
    check_fixed(names, layout.fixed);
  }

  /// The next data row with exactly `names.size()` fields, or false at the end. Trailing blank lines
  /// end the data; a blank line followed by more data is an error.
  bool next_row(std::span<const std::string> names) {
    while (pos_ < text_.size()) {
      const std::string_view line = next_line();
      ++line_number_;
      if (trim(line).empty()) {
        if (first_blank_ == 0) first_blank_ = line_number_;
        continue;
      }
      if (first_blank_ != 0)
        throw Error(at(first_blank_) + "blank line inside the data (only trailing blank lines are allowed)");
      split(line, names.size());
      if (fields_.size() < names.size())
        throw Error(at() + "column " + in_quotes(names[fields_.size()]) + ": missing (expected " +
                    std::to_string(names.size()) + " fields: " + header_form_ + "; got " +
                    std::to_string(fields_.size()) + ")");
      if (fields_.size() > names.size())
        throw Error(at() + "column " + std::to_string(names.size() + 1) + ": unexpected extra field '" +
                    detail::printable(fields_[names.size()]) + "' (expected " + std::to_string(names.size()) +
                    " fields: " + header_form_ + ")");
      ++rows_;
      return true;
    }
    return false;
  }

  std::size_t rows() const { return rows_; }
  std::size_t header_columns() const { return fields_.size(); }
  std::string_view field(std::size_t c) const { return fields_[c]; }

  std::uint64_t view(std::size_t c, std::string_view name) const {
    const auto parsed = parse_uint64(fields_[c]);
    if (!parsed)
      throw Error(at() + "column " + in_quotes(name) + ": " +
                  describe_parse_failure(parsed.status, fields_[c], "a non-negative integer"));
    return parsed.value;
  }

  double number(std::size_t c, std::string_view name) const {
    const auto parsed = parse_double(fields_[c]);
    if (!parsed) throw Error(at() + "column " + in_quotes(name) + ": " + describe_parse_failure(parsed.status, fields_[c]));
    return parsed.value;
  }

  void no_rows_check() const {
    if (rows_ == 0) throw Error(source_ + ": no data rows after the header (" + header_form_ + ")");
  }

 private:
  // The header's columns at file positions `at_columns` must be `names`, in order.
  void check_fixed(std::span<const std::string> names, std::span<const std::size_t> at_columns) const {
    for (std::size_t c = 0; c < names.size(); ++c) {
      if (c >= at_columns.size())
        throw Error(at() + "header: missing column " + in_quotes(names[c]) + " (expected " + header_form_ + ")");
      const std::string_view field = fields_[at_columns[c]];
      if (field != names[c])
        throw Error(at() + "header: column " + std::to_string(at_columns[c] + 1) + " is '" + detail::printable(field) +
                    "'; expected " + in_quotes(names[c]) + " (header " + header_form_ + ")");
    }
    if (at_columns.size() > names.size())
      throw Error(at() + "header: unexpected column " + std::to_string(at_columns[names.size()] + 1) + " '" +
                  detail::printable(fields_[at_columns[names.size()]]) + "' (expected " + header_form_ + ")");
  }

  // One line without its '\n' (and a trailing '\r'); advances pos_.
  std::string_view next_line() {
    const auto newline = text_.find('\n', pos_);
    std::string_view line =
        text_.substr(pos_, newline == std::string_view::npos ? std::string_view::npos : newline - pos_);
    pos_ = newline == std::string_view::npos ? text_.size() : newline + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return line;
  }

  // Splits on ',' and trims each field; stops after max_fields + 1 fields (enough to tell that there
  // are too many), so that a line of millions of commas costs no memory.
  void split(std::string_view line, std::size_t max_fields) {
    fields_.clear();
    for (std::size_t start = 0;;) {
      if (fields_.size() > max_fields) return;
      const auto comma = line.find(',', start);
      fields_.push_back(
          trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
      if (comma == std::string_view::npos) return;
      start = comma + 1;
    }
  }

  std::string_view text_;
  std::string source_;
  std::string header_form_;
  std::size_t pos_ = 0;
  std::size_t line_number_ = 0;
  std::size_t first_blank_ = 0;  // line of the first blank line after the data, 0 if none yet
  std::size_t rows_ = 0;
  std::size_t max_columns_;
  std::vector<std::string_view> fields_;
};

// "columns "w","x","y","z"" for messages about a group of columns.
std::string columns(std::span<const std::string> names, std::size_t first, std::size_t count) {
  std::string out = "columns ";
  for (std::size_t c = first; c < first + count; ++c) {
    if (c > first) out += ',';
    out += in_quotes(names[c]);
  }
  return out;
}

std::string columns_range(std::string_view first, std::string_view last) {
  return "columns " + in_quotes(first) + ".." + in_quotes(last);
}

std::string motion_columns() {
  const std::vector<std::string> names(kMotionColumns.begin(), kMotionColumns.end());
  return columns(names, 0, 4);
}

// The motion u of the current row. The first row's u is ignored by the filters: there it may also be
// left empty (all four fields), which reads as the identity.
Quaternion read_motion(const CsvReader& csv, const HeaderLayout& layout, bool first_row) {
  const auto& c = layout.motion;
  if (first_row && std::all_of(c.begin(), c.end(), [&](std::size_t k) { return csv.field(k).empty(); }))
    return Quaternion{};  // (1, 0, 0, 0)
  const Quaternion u{csv.number(c[0], kMotionColumns[0]), csv.number(c[1], kMotionColumns[1]),
                     csv.number(c[2], kMotionColumns[2]), csv.number(c[3], kMotionColumns[3])};
  if (const std::string e = check_unit_quaternion(u, "motion quaternion (u_w, u_x, u_y, u_z)"); !e.empty())
    throw Error(csv.at() + motion_columns() + ": " + e);
  return u;
}

}  // namespace

// --- readers --------------------------------------------------------------------------------------

RotationSequence parse_rotation_sequence_csv(std::string_view text, std::string_view source, const ReadLimits& limits) {
  const std::vector<std::string> names(kRotationColumns.begin(), kRotationColumns.end());
  CsvReader csv(text, source, join(names), limits);
  csv.header();
  const HeaderLayout layout = csv.motion_layout();
  csv.check_fixed(names, layout);
  if (layout.has_motion) csv.set_header_form(join(names) + ",u_w,u_x,u_y,u_z");
  const std::vector<std::size_t>& at = layout.fixed;
  RotationSequence seq;
  while (csv.next_row(layout.row_names)) {
    const std::uint64_t view = csv.view(at[0], names[0]);
    if (const std::string e = check_increasing(seq.views.empty(), seq.views.empty() ? 0 : seq.views.back(), view);
        !e.empty())
      throw Error(csv.at() + "column " + in_quotes(names[0]) + ": " + e);
    const Quaternion q{csv.number(at[1], names[1]), csv.number(at[2], names[2]), csv.number(at[3], names[3]),
                       csv.number(at[4], names[4])};
    if (const std::string e = check_unit_quaternion(q, "quaternion (w, x, y, z)"); !e.empty())
      throw Error(csv.at() + columns(names, 1, 4) + ": " + e);
    if (layout.has_motion) seq.motions.push_back(read_motion(csv, layout, seq.views.empty()));
    seq.views.push_back(view);
    seq.orientations.push_back(q);
  }
  csv.no_rows_check();
  return seq;
}

ViewSequence parse_view_sequence_csv(std::string_view text, std::string_view source, const ReadLimits& limits) {
  CsvReader csv(text, source, "view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_{D-1}", limits);
  // D from the header: every fixed column after cam_z must be p_0, p_1, ... in order, at least p_0.
  csv.header();
  const HeaderLayout layout = csv.motion_layout();
  const std::size_t fields = layout.fixed.size();
  const std::size_t D = fields > kViewColumns.size() ? fields - kViewColumns.size() : 0;
  const std::vector<std::string> names = view_columns(std::max<std::size_t>(D, 1));
  csv.check_fixed(names, layout);
  const std::string motion_form = layout.has_motion ? ",u_w,u_x,u_y,u_z" : "";
  if (D > 3) csv.set_header_form("view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_" + std::to_string(D - 1) + motion_form);
  else csv.set_header_form(join(names) + motion_form);
  const std::vector<std::size_t>& at = layout.fixed;
  ViewSequence seq;
  seq.direction_count = D;
  while (csv.next_row(layout.row_names)) {
    const std::uint64_t view = csv.view(at[0], names[0]);
    if (const std::string e = check_increasing(seq.views.empty(), seq.views.empty() ? 0 : seq.views.back(), view);
        !e.empty())
      throw Error(csv.at() + "column " + in_quotes(names[0]) + ": " + e);
    const Quaternion cam{csv.number(at[1], names[1]), csv.number(at[2], names[2]), csv.number(at[3], names[3]),
                         csv.number(at[4], names[4])};
    if (const std::string e = check_unit_quaternion(cam, "camera quaternion (cam_w, cam_x, cam_y, cam_z)"); !e.empty())
      throw Error(csv.at() + columns(names, 1, 4) + ": " + e);
    double sum = 0;
    for (std::size_t d = 0; d < D; ++d) {
      const std::size_t c = kViewColumns.size() + d;
      const double p = csv.number(at[c], names[c]);
      if (p < 0)
        throw Error(csv.at() + "column " + in_quotes(names[c]) + ": " + format_double(p) +
                    " is negative (probabilities must be >= 0)");
      sum += p;
      seq.probabilities.push_back(p);
    }
    if (const std::string e = check_probability_sum(sum); !e.empty())
      throw Error(csv.at() + columns_range(names[kViewColumns.size()], names.back()) + ": " + e);
    if (layout.has_motion) seq.motions.push_back(read_motion(csv, layout, seq.views.empty()));
    seq.views.push_back(view);
    seq.cameras.push_back(cam);
  }
  csv.no_rows_check();
  return seq;
}

std::vector<Eigen::Vector3d> parse_directions_csv(std::string_view text, std::string_view source, const ReadLimits& limits) {
  const std::vector<std::string> names(kDirectionColumns.begin(), kDirectionColumns.end());
  CsvReader csv(text, source, join(names), limits);
  csv.expect_header(names);
  std::vector<Eigen::Vector3d> directions;
  while (csv.next_row(names)) {
    Eigen::Vector3d d(csv.number(0, names[0]), csv.number(1, names[1]), csv.number(2, names[2]));
    if (const std::string e = check_direction(d); !e.empty()) throw Error(csv.at() + columns(names, 0, 3) + ": " + e);
    // Only what needs it is normalized, so that written unit vectors read back bit for bit.
    if (std::abs(d.norm() - 1) > 1e-15) d.normalize();
    directions.push_back(d);
  }
  csv.no_rows_check();
  return directions;
}

std::vector<Quaternion> parse_rotations_csv(std::string_view text, std::string_view source, const ReadLimits& limits) {
  const std::vector<std::string> names(kQuaternionColumns.begin(), kQuaternionColumns.end());
  CsvReader csv(text, source, join(names), limits);
  csv.expect_header(names);
  std::vector<Quaternion> rotations;
  while (csv.next_row(names)) {
    const Quaternion q{csv.number(0, names[0]), csv.number(1, names[1]), csv.number(2, names[2]), csv.number(3, names[3])};
    if (const std::string e = check_unit_quaternion(q, "quaternion (w, x, y, z)"); !e.empty())
      throw Error(csv.at() + columns(names, 0, 4) + ": " + e);
    rotations.push_back(q);
  }
  csv.no_rows_check();
  return rotations;
}

std::vector<Quaternion> read_rotations_csv(const std::filesystem::path& path, const ReadLimits& limits) {
  return parse_rotations_csv(read_text_file(path, limits), path.string(), limits);
}

RotationSequence read_rotation_sequence_csv(const std::filesystem::path& path, const ReadLimits& limits) {
  return parse_rotation_sequence_csv(read_text_file(path, limits), path.string(), limits);
}

ViewSequence read_view_sequence_csv(const std::filesystem::path& path, const ReadLimits& limits) {
  return parse_view_sequence_csv(read_text_file(path, limits), path.string(), limits);
}

std::vector<Eigen::Vector3d> read_directions_csv(const std::filesystem::path& path, const ReadLimits& limits) {
  return parse_directions_csv(read_text_file(path, limits), path.string(), limits);
}

// --- writers --------------------------------------------------------------------------------------

namespace {

void append_double(std::string& out, double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::general, 17);
  out.append(buffer, result.ptr);
}

void append_quaternion(std::string& out, const Quaternion& q) {
  for (const double v : {q.w, q.x, q.y, q.z}) {
    out += ',';
    append_double(out, v);
  }
}

[[noreturn]] void fail(std::string_view who, std::size_t row, std::uint64_t view, const std::string& what) {
  throw std::invalid_argument(std::string(who) + ": row " + std::to_string(row) + " (view " + std::to_string(view) +
                              "): " + what);
}

void check_motion_count(std::string_view who, std::size_t motions, std::size_t views) {
  if (motions != 0 && motions != views)
    throw std::invalid_argument(std::string(who) + ": " + std::to_string(motions) + " motions for " +
                                std::to_string(views) + " views (expected none, or one per view)");
}

// ",u_w,u_x,u_y,u_z" of row i, if the sequence has motions.
void append_motion(std::string& out, std::string_view who, const std::vector<Quaternion>& motions, std::size_t i,
                   std::uint64_t view) {
  if (motions.empty()) return;
  if (std::string e = check_unit_quaternion(motions[i], "motion quaternion"); !e.empty()) fail(who, i, view, e);
  append_quaternion(out, motions[i]);
}

}  // namespace

std::string format_rotation_sequence_csv(const RotationSequence& seq) {
  constexpr std::string_view who = "format_rotation_sequence_csv";
  if (seq.orientations.size() != seq.views.size())
    throw std::invalid_argument(std::string(who) + ": " + std::to_string(seq.orientations.size()) +
                                " orientations for " + std::to_string(seq.views.size()) +
                                " views (expected one per view)");
  if (seq.views.empty()) throw std::invalid_argument(std::string(who) + ": no rows (the reader requires at least one)");
  check_motion_count(who, seq.motions.size(), seq.views.size());
  std::string out = seq.motions.empty() ? "view,w,x,y,z\n" : "view,w,x,y,z,u_w,u_x,u_y,u_z\n";
  for (std::size_t i = 0; i < seq.size(); ++i) {
    if (std::string e = check_increasing(i == 0, i ? seq.views[i - 1] : 0, seq.views[i]); !e.empty())
      fail(who, i, seq.views[i], "view " + e);
    if (std::string e = check_unit_quaternion(seq.orientations[i], "quaternion"); !e.empty())
      fail(who, i, seq.views[i], e);
    out += std::to_string(seq.views[i]);
    append_quaternion(out, seq.orientations[i]);
    append_motion(out, who, seq.motions, i, seq.views[i]);
    out += '\n';
  }
  return out;
}

std::string format_view_sequence_csv(const ViewSequence& seq) {
  constexpr std::string_view who = "format_view_sequence_csv";
  const std::size_t D = seq.direction_count, n = seq.views.size();
  if (D == 0) throw std::invalid_argument(std::string(who) + ": direction_count is 0 (expected D >= 1)");
  if (seq.cameras.size() != n || seq.probabilities.size() != n * D)
    throw std::invalid_argument(std::string(who) + ": " + std::to_string(seq.cameras.size()) + " cameras and " +
                                std::to_string(seq.probabilities.size()) + " probabilities for " + std::to_string(n) +
                                " views and D = " + std::to_string(D) + " (expected " + std::to_string(n) + " and " +
                                std::to_string(n * D) + ")");
  if (n == 0) throw std::invalid_argument(std::string(who) + ": no rows (the reader requires at least one)");
  check_motion_count(who, seq.motions.size(), n);
  std::string out = join(view_columns(D));
  if (!seq.motions.empty()) out += ",u_w,u_x,u_y,u_z";
  out += '\n';
  for (std::size_t i = 0; i < n; ++i) {
    if (std::string e = check_increasing(i == 0, i ? seq.views[i - 1] : 0, seq.views[i]); !e.empty())
      fail(who, i, seq.views[i], "view " + e);
    if (std::string e = check_unit_quaternion(seq.cameras[i], "camera quaternion"); !e.empty())
      fail(who, i, seq.views[i], e);
    out += std::to_string(seq.views[i]);
    append_quaternion(out, seq.cameras[i]);
    double sum = 0;
    for (std::size_t d = 0; d < D; ++d) {
      const double p = seq.probabilities[i * D + d];
      if (!(std::isfinite(p) && p >= 0))
        fail(who, i, seq.views[i], "p_" + std::to_string(d) + " = " + format_double(p) + " (expected finite and >= 0)");
      sum += p;
      out += ',';
      append_double(out, p);
    }
    if (std::string e = check_probability_sum(sum); !e.empty()) fail(who, i, seq.views[i], e);
    append_motion(out, who, seq.motions, i, seq.views[i]);
    out += '\n';
  }
  return out;
}

std::string format_directions_csv(std::span<const Eigen::Vector3d> directions) {
  constexpr std::string_view who = "format_directions_csv";
  if (directions.empty()) throw std::invalid_argument(std::string(who) + ": no directions (the reader requires at least one)");
  std::string out = "x,y,z\n";
  for (std::size_t i = 0; i < directions.size(); ++i) {
    if (std::string e = check_direction(directions[i]); !e.empty())
      throw std::invalid_argument(std::string(who) + ": direction " + std::to_string(i) + ": " + e);
    for (int k = 0; k < 3; ++k) {
      if (k) out += ',';
      append_double(out, directions[i][k]);
    }
    out += '\n';
  }
  return out;
}

void write_rotation_sequence_csv(std::ostream& out, const RotationSequence& sequence) {
  out << format_rotation_sequence_csv(sequence);
}
void write_view_sequence_csv(std::ostream& out, const ViewSequence& sequence) { out << format_view_sequence_csv(sequence); }
void write_directions_csv(std::ostream& out, std::span<const Eigen::Vector3d> directions) {
  out << format_directions_csv(directions);
}
void write_rotation_sequence_csv(const std::filesystem::path& path, const RotationSequence& sequence) {
  write_text_file(path, format_rotation_sequence_csv(sequence));
}
void write_view_sequence_csv(const std::filesystem::path& path, const ViewSequence& sequence) {
  write_text_file(path, format_view_sequence_csv(sequence));
}
void write_directions_csv(const std::filesystem::path& path, std::span<const Eigen::Vector3d> directions) {
  write_text_file(path, format_directions_csv(directions));
}

}  // namespace bmm::io
