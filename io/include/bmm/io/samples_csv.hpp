#pragma once
// Quaternion samples as CSV:
//
//   w,x,y,z[,weight]          header required; columns found by name, in any order
//   0.5,0.5,0.5,0.5[,2.0]     one unit quaternion (|q| within 1e-6 of 1) per line, weights >= 0
//
// Fields may carry surrounding spaces or tabs, lines may end in CRLF, blank lines may follow the
// data (not interrupt it). Numbers are parsed strictly (std::from_chars, the whole field).
#include "bmm/io/error.hpp"
#include "bmm/io/text.hpp"
#include "bmm/kernels/soa.hpp"

#include <filesystem>
#include <iosfwd>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace bmm::io {

/// Largest accepted | |q| - 1 | of a sample.
using bmm::kUnitNormTolerance;  // (kernels/quaternion.hpp)

struct SampleSet {
  QuaternionArray<double> samples;
  /// One per sample if the file has a "weight" column, empty otherwise (equal weights, the
  /// convention of fit_bingham).
  std::vector<double> weights;
};

/// Parses sample CSV text; `source` names it in error messages. Throws io::Error as
/// "SOURCE:LINE: column \"y\": 'abc' is not a number" (also: wrong field count, NaN/Inf, non-unit
/// quaternion, negative weight, bad or missing header, empty input, no data rows; a header of more than
/// limits.max_csv_columns fields, refused before it is split).
SampleSet parse_samples_csv(std::string_view text, std::string_view source = "<string>", const ReadLimits& limits = {});
/// read_text_file + parse_samples_csv with the path as the source.
SampleSet read_samples_csv(const std::filesystem::path& path, const ReadLimits& limits = {});

/// Header "w,x,y,z" (",weight" if `weights` is non-empty; then it must have one per sample), then
/// one line per sample with 17 significant digits (exact round trip).
void write_samples_csv(std::ostream& out, QuaternionSpan<double> samples, std::span<const double> weights = {});
std::string format_samples_csv(QuaternionSpan<double> samples, std::span<const double> weights = {});
void write_samples_csv(const std::filesystem::path& path, QuaternionSpan<double> samples,
                       std::span<const double> weights = {});

}  // namespace bmm::io
