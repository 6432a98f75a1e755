// The sweep's JSON config reader (sweep.hpp, docs/formats.md "Sweep config").
#include "bmm/experiments/sweep.hpp"

#include "sweep_support.hpp"

#include "bmm/io/text.hpp"
#include "json_error.hpp"
#include "printable.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <stdexcept>

namespace bmm {
namespace {

using namespace sweep_detail;
using Json = nlohmann::json;

[[noreturn]] void config_error(std::string_view source, std::string_view field, const std::string& what) {
  throw std::invalid_argument(std::string(source) + ": field \"" + std::string(field) + "\": " + what);
}

// A value for a message, bounded: a scalar as written (cut to 40 bytes), an array or object by its type
// only (dumping it would copy, and recurse over, whatever the config holds there).
std::string describe(const Json& v) {
  if (v.is_array() || v.is_object()) return std::string("an ") + v.type_name();
  return detail::printable(v.dump(), 40);
}

const Json& array_field(std::string_view source, std::string_view field, const Json& v) {
  if (!v.is_array()) config_error(source, field, "expected an array, got " + std::string(v.type_name()));
  return v;
}

double number(std::string_view source, const std::string& field, const Json& v) {
  if (!v.is_number()) config_error(source, field, "expected a number, got " + std::string(v.type_name()));
  return v.get<double>();
}

std::uint64_t count(std::string_view source, const std::string& field, const Json& v) {
  if (!v.is_number_integer() || (v.is_number_integer() && !v.is_number_unsigned() && v.get<std::int64_t>() < 0))
    config_error(source, field, "expected a non-negative integer, got " + describe(v));
  return v.get<std::uint64_t>();
}

std::vector<double> numbers(std::string_view source, const std::string& field, const Json& v) {
  array_field(source, field, v);
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(number(source, field + "[" + std::to_string(i) + "]", v[i]));
  return out;
}

std::vector<std::size_t> counts(std::string_view source, const std::string& field, const Json& v) {
  array_field(source, field, v);
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < v.size(); ++i)
    out.push_back(static_cast<std::size_t>(count(source, field + "[" + std::to_string(i) + "]", v[i])));
  return out;
}

bool boolean(std::string_view source, const std::string& field, const Json& v) {
  if (!v.is_boolean()) config_error(source, field, "expected true or false, got " + describe(v));
  return v.get<bool>();
}

constexpr const char* kFields =
    "table, particles, n_max, product_weights, gaussian_alpha, symmetric_alpha, kappa, symmetry_folds, "
    "symmetry_axis, baselines, late_views, map_samples, map_refine, histogram_rotations";

}  // namespace

SweepGrid read_sweep_config(std::string_view json_text, std::string_view source, const SweepGrid& base,
                            SweepOptions* options, int* table) {
  io::check_json_depth(json_text, source);  // before parsing: nlohmann's values are recursive
  Json j;
  try {
    j = Json::parse(json_text);
  } catch (const Json::exception& e) {
    throw std::invalid_argument(std::string(source) + ": not valid JSON (" + detail::json_error_message(e) + ")");
  }
  if (!j.is_object()) throw std::invalid_argument(std::string(source) + ": expected a JSON object of sweep fields");
  SweepGrid g = base;
  if (j.contains("table")) {
    const std::uint64_t t = count(source, "table", j["table"]);
    if (t != 1 && t != 3) config_error(source, "table", describe(j["table"]) + " is not 1 or 3 (Table I or Table III)");
    g = t == 1 ? table1_grid() : table3_grid();
    if (table) *table = static_cast<int>(t);
  }
  for (const auto& [key, v] : j.items()) {
    if (key == "table") continue;
    if (key == "particles") g.particles = counts(source, key, v);
    else if (key == "n_max") g.n_max = counts(source, key, v);
    else if (key == "product_weights") {
      array_field(source, key, v);
      g.product_weights.clear();
      for (const auto& w : v) {
        if (w == "exact") g.product_weights.push_back(true);
        else if (w == "dropped") g.product_weights.push_back(false);
        else config_error(source, key, describe(w) + " is not \"exact\" or \"dropped\"");
      }
    } else if (key == "gaussian_alpha") {
      array_field(source, key, v);
      g.gaussian_alpha.clear();
      for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string f = key + "[" + std::to_string(i) + "]";
        const std::vector<double> a = numbers(source, f, v[i]);
        if (a.size() != 2) config_error(source, f, "expected 2 weights (noise, outlier), got " + std::to_string(a.size()));
        g.gaussian_alpha.push_back({a[0], a[1]});
      }
    } else if (key == "symmetric_alpha") {
      array_field(source, key, v);
      g.symmetric_alpha.clear();
      for (std::size_t i = 0; i < v.size(); ++i) g.symmetric_alpha.push_back(numbers(source, key + "[" + std::to_string(i) + "]", v[i]));
    } else if (key == "kappa") g.kappa = numbers(source, key, v);
    else if (key == "symmetry_folds") {
      const std::uint64_t f = count(source, key, v);
      if (f < 1 || f > static_cast<std::uint64_t>(kMaxFolds)) config_error(source, key, describe(v) + " is out of range (expected 1 to 1000)");
      g.symmetry_folds = static_cast<int>(f);
    } else if (key == "symmetry_axis") {
      const std::vector<double> a = numbers(source, key, v);
      if (a.size() != 3) config_error(source, key, "expected 3 numbers [x, y, z], got " + std::to_string(a.size()));
      g.symmetry_axis = {a[0], a[1], a[2]};
    } else if (key == "baselines") g.baselines = boolean(source, key, v);
    else if (key == "late_views" || key == "map_samples" || key == "map_refine" || key == "histogram_rotations") {
      SweepOptions ignored;
      SweepOptions& o = options ? *options : ignored;
      if (key == "late_views") o.late_views = static_cast<std::size_t>(count(source, key, v));
      else if (key == "map_samples") o.map.samples = static_cast<std::size_t>(count(source, key, v));
      else if (key == "map_refine") o.map.refine = boolean(source, key, v);
      else o.histogram.rotations = static_cast<std::size_t>(count(source, key, v));
      if (const std::string e = o.validate(); !e.empty()) config_error(source, key, e);
    } else {
      config_error(source, key, std::string("unknown field (expected one of ") + kFields + ")");
    }
  }
  if (const std::string e = g.validate(); !e.empty()) {
    const std::string field = e.substr(0, e.find(':'));
    throw std::invalid_argument(std::string(source) + ": field \"" + field.substr(0, field.find('[')) + "\": " + e);
  }
  return g;
}

}  // namespace bmm
