#pragma once
// The Bingham reader on an already parsed JSON value: parse_bingham_json's checks and messages, for
// the mixture reader's components (no dump and re-parse of each component).
#include "bmm/models/bingham.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace bmm::io {

/// `j` as a Bingham {"kappa", "V"}; throws io::Error starting with `source` (parse_bingham_json's messages).
Bingham bingham_from_json_value(const nlohmann::json& j, const std::string& source);

}  // namespace bmm::io
