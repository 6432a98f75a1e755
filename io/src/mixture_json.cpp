#include "format_number.hpp"
#include "bmm/io/mixture_json.hpp"

#include "bmm/io/bingham_json.hpp"
#include "bmm/io/text.hpp"
#include "bingham_json_value.hpp"
#include "json_error.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace bmm::io {
namespace {

using Json = nlohmann::json;

constexpr const char* kFormat =
    R"({"components": [{"weight": w, "kappa": [k1, k2, k3], "V": [v1, v2, v3, v4]}, ...]} with each v_i = [w, x, y, z])";

std::string type_name(const Json& j) {
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_null()) return "null";
  if (j.is_array()) return "an array";
  return "an object";
}

std::string format_double(double v) { return bmm::detail::format_number(v, 6); }

// Left-to-right double sum, the order BinghamMixture's constructor adds the weights in.
double sum_of(std::span<const double> w) {
  double s = 0;
  for (const double v : w) s += v;
  return s;
}

}  // namespace

std::vector<double> exact_sum_weights(std::span<const double> weights) {
  if (weights.empty()) throw std::invalid_argument("exact_sum_weights: no weights");
  std::size_t largest = 0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (!(std::isfinite(weights[i]) && weights[i] >= 0))
      throw std::invalid_argument("exact_sum_weights: weight " + std::to_string(i) + " = " + format_double(weights[i]) +
                                  " must be finite and >= 0");
    if (weights[i] > weights[largest]) largest = i;
  }
  std::vector<double> w(weights.begin(), weights.end());
  if (!(std::abs(sum_of(w) - 1) <= BinghamMixture::kWeightSumTolerance))
    throw std::invalid_argument("exact_sum_weights: the weights sum to " + bmm::detail::format_number(sum_of(w)) +
                                " (expected 1 within " + format_double(BinghamMixture::kWeightSumTolerance) + ")");
  if (sum_of(w) == 1) return w;
  // (1) The largest weight: a correction step or two, then single ulps while the sum moves towards 1.
  // The sum is non-decreasing in w[largest], in steps of one ulp near 1 except where a later addition
  // rounds a tie to even (then it can step over 1 by two ulps): detected, and (2) takes over.
  constexpr double inf = std::numeric_limits<double>::infinity();
  const double original = w[largest];
  for (int i = 0; i < 4 && sum_of(w) != 1; ++i) w[largest] += 1 - sum_of(w);
  const bool below = sum_of(w) < 1;
  for (int step = 0; step < 256 && w[largest] >= 0; ++step) {
    const double s = sum_of(w);
    if (s == 1) return w;
    if ((s < 1) != below) break;  // stepped over 1
    w[largest] = std::nextafter(w[largest], below ? inf : -inf);
  }
  // (2) The last non-zero weight becomes 1 - (the sum before it), Q. If Q >= 1/2 the subtraction is
  // exact (Sterbenz) and Q + (1 - Q) = 1; if Q < 1/2, 1 - Q in (1/2, 1] is off by at most 2^-54, and
  // Q + fl(1 - Q) rounds to 1. The weights after it are zero and add nothing. A change of at most the
  // sum's rounding error, a few 2^-53.
  w[largest] = original;
  std::size_t last = w.size() - 1;
  while (w[last] == 0) --last;  // some weight is > 0: they sum to ~1
  double before = 0;
  for (std::size_t i = 0; i < last; ++i) before += w[i];
  w[last] = 1 - before;
  if (!(w[last] >= 0 && sum_of(w) == 1)) throw std::logic_error("exact_sum_weights: no exact sum found");  // unreachable
  return w;
}

BinghamMixture parse_mixture_json(std::string_view text, std::string_view source_view, const ReadLimits& limits) {
  const std::string source(source_view);
  check_json_depth(text, source, limits.max_json_depth);
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::exception& e) {
    throw Error(source + ": " + detail::json_error_message(e));
  }
  if (!j.is_object()) throw Error(source + ": expected a JSON object " + std::string(kFormat) + ", got " + type_name(j));
  const auto it = j.find("components");
  if (it == j.end()) throw Error(source + ": missing field \"components\" (expected " + kFormat + ")");
  const Json& components = *it;
  if (!components.is_array())
    throw Error(source + ": field \"components\" must be an array of components, got " + type_name(components));
  if (components.empty()) throw Error(source + ": field \"components\" is empty (expected at least one component)");

  std::vector<double> weights;
  std::vector<Bingham> binghams;
  weights.reserve(components.size());
  binghams.reserve(components.size());
  for (std::size_t i = 0; i < components.size(); ++i) {
    const std::string where = source + ": components[" + std::to_string(i) + "]";
    const Json& c = components[i];
    if (!c.is_object())
      throw Error(where + " must be an object {\"weight\": w, \"kappa\": [...], \"V\": [...]}, got " + type_name(c));
    const auto w = c.find("weight");
    if (w == c.end()) throw Error(where + ": missing field \"weight\" (expected " + kFormat + ")");
    if (!w->is_number()) throw Error(where + ": field \"weight\" must be a number, got " + type_name(*w));
    const double weight = w->get<double>();
    if (!(std::isfinite(weight) && weight >= 0))
      throw Error(where + ": field \"weight\" is " + format_double(weight) + " (expected a finite number >= 0)");
    weights.push_back(weight);
    // The Bingham fields by the Bingham reader (same rules and messages), its source naming the component;
    // on the parsed value (other fields of the component, however large, are neither copied nor dumped).
    binghams.push_back(bingham_from_json_value(c, where));
  }
  const double sum = sum_of(weights);
  if (!(std::abs(sum - 1) <= BinghamMixture::kWeightSumTolerance))
    throw Error(source + ": field \"weight\": the weights of the " + std::to_string(weights.size()) +
                " components sum to " + bmm::detail::format_number(sum) + " (expected 1 within " +
                format_double(BinghamMixture::kWeightSumTolerance) + ")");
  try {
    return BinghamMixture(std::move(weights), std::move(binghams));
  } catch (const std::invalid_argument& e) {
    throw Error(source + ": " + e.what());
  }
}

BinghamMixture read_mixture_json(const std::filesystem::path& path, const ReadLimits& limits) {
  return parse_mixture_json(read_text_file(path, limits), path.string(), limits);
}

std::string format_mixture_json(const BinghamMixture& mixture) {
  if (mixture.empty()) throw std::invalid_argument("format_mixture_json: the mixture is empty");
  const std::vector<double> weights = exact_sum_weights(mixture.weights());
  nlohmann::ordered_json j;
  j["components"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < mixture.size(); ++i) {
    const Bingham& b = mixture.component(i);
    nlohmann::ordered_json c;
    c["weight"] = weights[i];
    const auto& k = b.kappa();
    c["kappa"] = {k[0], k[1], k[2]};
    c["V"] = nlohmann::ordered_json::array();
    for (int col = 0; col < 4; ++col) {
      const auto v = b.basis().col(col);
      c["V"].push_back({v[0], v[1], v[2], v[3]});
    }
    j["components"].push_back(std::move(c));
  }
  return format_json(j.dump());
}

void write_mixture_json(const std::filesystem::path& path, const BinghamMixture& mixture) {
  write_text_file(path, format_mixture_json(mixture));
}

}  // namespace bmm::io
