#pragma once
// Measurement sequences as CSV (the formats are documented in docs/formats.md):
//
//   rotation-measurement sequence (paper III-A)   view,w,x,y,z
//   view-classification sequence (paper III-B)    view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_{D-1}
//   training view directions (object frame)       x,y,z
//   a list of rotations (e.g. a symmetry group)   w,x,y,z
//
// The two sequences may carry four more columns u_w,u_x,u_y,u_z, found by name anywhere in the
// header (all four or none): u_t, the known rotation of the object between view t-1 and view t
// (x_t = n_t o u_t o x_{t-1}, world frame; docs/formats.md). The filters ignore row 0's u, which may
// also be left empty (four empty fields read as the identity); every other u is a unit quaternion
// within 1e-6, returned as written. Without the columns `motions` is empty (the object is static).
//
// The header is required and its other columns are fixed, in this order. View numbers are non-negative
// integers, strictly increasing (gaps allowed: a view without a detection is simply missing).
// Quaternions are (w, x, y, z), Hamilton, unit within 1e-6; they are returned as written (the
// measurement models normalize), so that a file written by the writers below reads back bit for bit.
// Class probabilities are >= 0 and sum to 1 within 1e-6 per row, also returned as written.
// Directions are unit 3-vectors within 1e-6 and are returned normalized.
//
// Fields may carry surrounding spaces or tabs, lines may end in CRLF, a UTF-8 byte-order mark is
// skipped, blank lines may follow the data (not interrupt it). Numbers are parsed strictly (the whole
// field; NaN and Inf rejected). Every reader throws io::Error (a std::invalid_argument) naming the
// first problem as "SOURCE:LINE: column \"w\": 'abc' is not a number".
#include "bmm/io/error.hpp"
#include "bmm/io/text.hpp"
#include "bmm/kernels/quaternion.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace bmm::io {

/// One measured object orientation (world from object) per view.
struct RotationSequence {
  std::vector<std::uint64_t> views;
  std::vector<Quaternion> orientations;
  /// u_t per view (row 0's ignored), or empty: no motion columns.
  std::vector<Quaternion> motions;

  std::size_t size() const { return views.size(); }
};

/// Per view: the camera orientation (camera to world) and the class probabilities p(D = d | f) over
/// the D training directions, row-major (probabilities[i * D + d]).
struct ViewSequence {
  std::size_t direction_count = 0;  ///< D, from the header
  std::vector<std::uint64_t> views;
  std::vector<Quaternion> cameras;
  std::vector<double> probabilities;
  /// u_t per view (row 0's ignored), or empty: no motion columns.
  std::vector<Quaternion> motions;

  std::size_t size() const { return views.size(); }
  /// The D probabilities of row i.
  std::span<const double> probabilities_of(std::size_t i) const {
    return std::span<const double>(probabilities).subspan(i * direction_count, direction_count);
  }
};

/// Largest accepted |sum_d p_d - 1| of a row, and | |v| - 1 | of a direction.
inline constexpr double kSequenceProbabilitySumTolerance = 1e-6;
inline constexpr double kDirectionNormTolerance = 1e-6;

/// Parse CSV text; `source` names it in the messages (a file name, or a label for strings). A line of
/// more than limits.max_csv_columns fields is refused before it is split ("SOURCE:1: header: more than
/// 4096 columns (the limit; ...)"); a data line is split no further than one field past the header's.
RotationSequence parse_rotation_sequence_csv(std::string_view text, std::string_view source = "<string>",
                                             const ReadLimits& limits = {});
ViewSequence parse_view_sequence_csv(std::string_view text, std::string_view source = "<string>",
                                     const ReadLimits& limits = {});
std::vector<Eigen::Vector3d> parse_directions_csv(std::string_view text, std::string_view source = "<string>",
                                                  const ReadLimits& limits = {});

/// A list of rotations, one unit quaternion (within 1e-6) per row, returned as written.
std::vector<Quaternion> parse_rotations_csv(std::string_view text, std::string_view source = "<string>",
                                            const ReadLimits& limits = {});

/// read_text_file + parse with the path as the source.
RotationSequence read_rotation_sequence_csv(const std::filesystem::path& path, const ReadLimits& limits = {});
ViewSequence read_view_sequence_csv(const std::filesystem::path& path, const ReadLimits& limits = {});
std::vector<Eigen::Vector3d> read_directions_csv(const std::filesystem::path& path, const ReadLimits& limits = {});
std::vector<Quaternion> read_rotations_csv(const std::filesystem::path& path, const ReadLimits& limits = {});

/// Header, then one line per row, numbers with 17 significant digits (exact round trip); the motion
/// columns last, if `motions` is not empty (then one per view, each a unit quaternion). The data are
/// checked against the readers' rules first (sizes, increasing views, unit quaternions, probabilities,
/// unit directions): std::invalid_argument naming the row otherwise, so that no file is written that
/// the readers would reject.
std::string format_rotation_sequence_csv(const RotationSequence& sequence);
std::string format_view_sequence_csv(const ViewSequence& sequence);
std::string format_directions_csv(std::span<const Eigen::Vector3d> directions);
void write_rotation_sequence_csv(std::ostream& out, const RotationSequence& sequence);
void write_view_sequence_csv(std::ostream& out, const ViewSequence& sequence);
void write_directions_csv(std::ostream& out, std::span<const Eigen::Vector3d> directions);
void write_rotation_sequence_csv(const std::filesystem::path& path, const RotationSequence& sequence);
void write_view_sequence_csv(const std::filesystem::path& path, const ViewSequence& sequence);
void write_directions_csv(const std::filesystem::path& path, std::span<const Eigen::Vector3d> directions);

}  // namespace bmm::io
