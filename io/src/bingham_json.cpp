#include "format_number.hpp"
#include "bmm/io/bingham_json.hpp"
#include "bingham_json_value.hpp"

#include "bmm/io/text.hpp"
#include "json_error.hpp"
#include "printable.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

namespace bmm::io {
namespace {

using Json = nlohmann::json;

constexpr const char* kFormat = R"({"kappa": [k1, k2, k3], "V": [v1, v2, v3, v4]} with each v_i = [w, x, y, z])";

std::string type_name(const Json& j) {
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_null()) return "null";
  if (j.is_array()) return "an array";
  return "an object";
}

std::string format_double(double v) { return detail::format_number(v, 6); }

// Exactly `n` numbers, each finite; `what` is how the message names the array ("field \"kappa\"",
// "V[2]").
template <int N>
Eigen::Matrix<double, N, 1> read_numbers(const Json& j, const std::string& what, const std::string& source) {
  const std::string expected = what + " must be an array of " + std::to_string(N) + " numbers, got ";
  if (!j.is_array()) throw Error(source + ": " + expected + type_name(j));
  if (j.size() != static_cast<std::size_t>(N)) throw Error(source + ": " + expected + std::to_string(j.size()));
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) {
    const Json& e = j[static_cast<std::size_t>(i)];
    if (!e.is_number())
      throw Error(source + ": " + expected + type_name(e) + " at index " + std::to_string(i));
    v[i] = e.get<double>();
    // JSON has no NaN or Inf and nlohmann rejects overflowing literals; checked all the same.
    if (!std::isfinite(v[i]))
      throw Error(source + ": " + what + " element " + std::to_string(i) + " is not finite (" +
                  format_double(v[i]) + ")");
  }
  return v;
}

const Json& field(const Json& j, const char* name, const std::string& source) {
  const auto it = j.find(name);
  if (it == j.end()) throw Error(source + ": missing field \"" + name + "\" (expected " + kFormat + ")");
  return *it;
}

}  // namespace

Bingham parse_bingham_json(std::string_view text, std::string_view source_view, const ReadLimits& limits) {
  const std::string source(source_view);
  if (trim(text).empty()) throw Error(source + ": empty file (expected " + kFormat + ")");
  check_json_depth(text, source, limits.max_json_depth);
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::exception& e) {
    throw Error(source + ": " + detail::json_error_message(e));
  }
  return bingham_from_json_value(j, source);
}

Bingham bingham_from_json_value(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) throw Error(source + ": expected a JSON object " + kFormat + ", got " + type_name(j));

  const Eigen::Vector3d kappa = read_numbers<3>(field(j, "kappa", source), "field \"kappa\"", source);
  const Json& columns = field(j, "V", source);
  if (!columns.is_array() || columns.size() != 4)
    throw Error(source + ": field \"V\" must be an array of 4 quaternions [w, x, y, z] (the columns v1..v4), got " +
                (columns.is_array() ? std::to_string(columns.size()) : type_name(columns)));
  Eigen::Matrix4d V;
  for (int i = 0; i < 4; ++i) {
    const std::string name = "V[" + std::to_string(i) + "]";
    V.col(i) = read_numbers<4>(columns[static_cast<std::size_t>(i)], name, source);
    // Checked here, before the constructor's orthonormality test, to name the offending column.
    const double norm = V.col(i).norm();
    if (std::abs(norm * norm - 1) > Bingham::kOrthonormalityTolerance)
      throw Error(source + ": " + name + " has norm " + format_double(norm) +
                  " (each column of V must be a unit quaternion [w, x, y, z])");
  }
  try {
    return Bingham(kappa, V);
  } catch (const std::invalid_argument& e) {
    throw Error(source + ": " + e.what());
  }
}

Bingham read_bingham_json(const std::filesystem::path& path, const ReadLimits& limits) {
  return parse_bingham_json(read_text_file(path, limits), path.string(), limits);
}

std::string format_bingham_json(const Bingham& b, const ExtraFields& extra) {
  nlohmann::ordered_json j;
  const auto& k = b.kappa();
  j["kappa"] = {k[0], k[1], k[2]};
  j["V"] = nlohmann::ordered_json::array();
  for (int i = 0; i < 4; ++i) {
    const auto c = b.basis().col(i);
    j["V"].push_back({c[0], c[1], c[2], c[3]});
  }
  const auto m = b.mode();
  j["mode"] = {m[0], m[1], m[2], m[3]};
  j["logF"] = b.log_normalizer();
  for (const auto& [name, value] : extra) j[name] = value;
  return format_json(j.dump());
}

void write_bingham_json(const std::filesystem::path& path, const Bingham& b, const ExtraFields& extra) {
  write_text_file(path, format_bingham_json(b, extra));
}

}  // namespace bmm::io
