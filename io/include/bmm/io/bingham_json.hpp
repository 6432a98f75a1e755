#pragma once
// Bingham distributions as JSON (paper eq. 4: B(x) = exp(sum_i k_i (v_i . x)^2) / F(K)):
//
//   {"kappa": [k1, k2, k3], "V": [v1, v2, v3, v4]}     each v_i = [w, x, y, z]
//
// "V" lists the COLUMNS of the orthonormal basis, each a quaternion in (w, x, y, z) order; v4 is the
// mode. The reader requires exactly these two fields and ignores any others; the writer adds
// "mode" (= v4) and "logF" (log of the normalization constant F(K), area of S^3 included) for
// readers that want them, and writes every double in shortest round-trip form (read back exactly).
#include "bmm/io/error.hpp"
#include "bmm/io/text.hpp"
#include "bmm/models/bingham.hpp"

#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace bmm::io {

/// Parses Bingham JSON text; `source` names the text in error messages (a file name). Throws
/// io::Error naming `source` and the problem: JSON syntax (with line and column), a missing field,
/// a field of the wrong shape ("field \"kappa\" must be an array of 3 numbers, got 2"), a non-finite
/// number, a column that is not a unit quaternion ("V[2] has norm 1.3"; V[i] is 0-based, so V[3]
/// is the mode), or what the Bingham constructor rejects (k_i > 0, V not orthonormal).
Bingham parse_bingham_json(std::string_view text, std::string_view source = "<string>", const ReadLimits& limits = {});
/// read_text_file + parse_bingham_json with the path as the source. Both refuse JSON nested deeper than
/// limits.max_json_depth before parsing it ("SOURCE: JSON nested deeper than 64 levels at byte N").
Bingham read_bingham_json(const std::filesystem::path& path, const ReadLimits& limits = {});

/// Extra top-level numbers appended after the Bingham fields (e.g. {"log_integral", -2.98}).
using ExtraFields = std::vector<std::pair<std::string, double>>;

/// {"kappa", "V", "mode", "logF", extras...} formatted by format_json (ends with a newline).
std::string format_bingham_json(const Bingham& b, const ExtraFields& extra = {});
void write_bingham_json(const std::filesystem::path& path, const Bingham& b, const ExtraFields& extra = {});

}  // namespace bmm::io
