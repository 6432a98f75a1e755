#pragma once
// Bingham mixtures as JSON (paper eq. 5: BMM(x) = sum_i alpha_i B(x; K_i, V_i)):
//
//   {"components": [{"weight": alpha_1, "kappa": [k1, k2, k3], "V": [v1, v2, v3, v4]}, ...]}
//
// Each component has the conventions of bmm/io/bingham_json.hpp: "V" lists the COLUMNS of the
// orthonormal basis, each a quaternion [w, x, y, z]; v4 is the mode. The reader requires "components"
// (a non-empty array) and, in each component, exactly these three fields, and ignores any others; the
// weights must be finite, >= 0 and sum to 1 within BinghamMixture::kWeightSumTolerance (1e-9).
//
// Exact round trip. The writer writes every double with 17 significant digits. The mixture divides
// its weights by their (floating-point) sum, which moves a weight by an ulp whenever that sum is not
// exactly 1, so the writer writes weights whose left-to-right double sum is exactly 1
// (exact_sum_weights): the stored ones with the largest moved by a few ulps or, rarely, the last
// non-zero one replaced by 1 minus the sum before it (a change of a few 2^-53). Reading then divides
// by 1: the mixture read back has the written weights bit for bit, and writing it again gives the
// same bytes (format(parse(text)) == text for every text format_mixture_json wrote). Kappas and bases
// round-trip exactly as in bingham_json.
#include "bmm/io/error.hpp"
#include "bmm/io/text.hpp"
#include "bmm/models/mixture.hpp"

#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace bmm::io {

/// Parses mixture JSON; `source` names the text in error messages (a file name). Throws io::Error
/// "SOURCE: ..." naming the problem and where: JSON syntax (line and column), a missing or misshapen
/// field ("components[2]: field \"kappa\" must be an array of 3 numbers, got 2"), a weight that is
/// not a finite number >= 0 ("components[1]: field \"weight\" is -0.5 (expected a finite number >= 0)"),
/// a V column that is not a unit quaternion ("components[0]: V[2] has norm 1.3"), a Bingham the
/// constructor rejects ("components[0]: Bingham: ..."), or weights not summing to 1 ("field
/// \"weight\": the weights of the 3 components sum to 0.9 (expected 1 within 1e-09)").
BinghamMixture parse_mixture_json(std::string_view text, std::string_view source = "<string>", const ReadLimits& limits = {});
/// read_text_file + parse_mixture_json with the path as the source. Both refuse JSON nested deeper than
/// limits.max_json_depth before parsing it ("SOURCE: JSON nested deeper than 64 levels at byte N").
BinghamMixture read_mixture_json(const std::filesystem::path& path, const ReadLimits& limits = {});

/// The weights as the writer writes them: `weights` with a left-to-right double sum of exactly 1.
/// Unchanged if it already is; otherwise the largest weight (the first of equals) is moved by a few
/// ulps, or, where a later addition's round-half-to-even steps the sum over 1, the last non-zero
/// weight is set to 1 minus the sum before it instead (exact by Sterbenz's lemma; a change of at most
/// the sum's rounding error). One weight changes. The input must be finite, >= 0 and sum to 1 within
/// BinghamMixture::kWeightSumTolerance (as a mixture's weights do); std::invalid_argument otherwise.
std::vector<double> exact_sum_weights(std::span<const double> weights);

/// {"components": [{"weight", "kappa", "V"}, ...]} formatted by format_json (ends with a newline).
/// The mixture must not be empty (std::invalid_argument).
std::string format_mixture_json(const BinghamMixture& mixture);
void write_mixture_json(const std::filesystem::path& path, const BinghamMixture& mixture);

}  // namespace bmm::io
