// bmm fuse: the CSV and JSON lines of its estimates (fuse_writers.hpp).
#include "fuse_writers.hpp"

#include "common.hpp"

#include <cstdio>
#include <string>
#include <utility>

namespace bmm::cli::fuse {
std::string format17(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

namespace {

// A stage time, or null for the stages the filter does not have (one key set for both filters).
nlohmann::ordered_json stage(bool has, double seconds) { return has ? nlohmann::ordered_json(seconds) : nullptr; }

}  // namespace

nlohmann::ordered_json summary_json(const StepSummary& s, FilterKind filter, double map_seconds,
                                    std::optional<double> predict_seconds) {
  const bool smc = filter == FilterKind::smc, mr = !smc;
  nlohmann::ordered_json j;
  j["step"] = s.step;
  j["seconds"] = s.seconds;
  if (predict_seconds) j["predict_seconds"] = *predict_seconds;
  j["weighting_seconds"] = stage(smc, s.weighting_seconds);
  j["resampling_seconds"] = stage(smc, s.resampling_seconds);
  j["fit_seconds"] = stage(smc, s.fit_seconds);
  j["sampling_seconds"] = stage(smc, s.sampling_seconds);
  j["product_seconds"] = stage(mr, s.product_seconds);
  j["reduction_seconds"] = stage(mr, s.reduction_seconds);
  j["map_seconds"] = map_seconds;
  j["effective_sample_size"] = stage(smc, s.effective_sample_size);
  j["components"] = s.components;
  j["components_before_reduction"] = mr ? nlohmann::ordered_json(s.components_before_reduction) : nullptr;
  j["threads_requested"] = s.threads_requested;
  j["threads_used"] = s.threads_used;
  return j;
}

nlohmann::ordered_json baseline_summary_json(std::size_t step, double seconds, std::optional<double> map_seconds) {
  nlohmann::ordered_json j;
  j["step"] = step;
  j["seconds"] = seconds;
  for (const char* key : {"weighting_seconds", "resampling_seconds", "fit_seconds", "sampling_seconds",
                          "product_seconds", "reduction_seconds"})
    j[key] = nullptr;
  j["map_seconds"] = map_seconds ? nlohmann::ordered_json(*map_seconds) : nullptr;
  j["effective_sample_size"] = nullptr;
  j["components"] = nullptr;
  j["components_before_reduction"] = nullptr;
  j["threads_requested"] = nullptr;
  j["threads_used"] = 1;
  return j;
}

void write_header(bool json, bool truth) {
  if (!json) write_stdout(truth ? "view,w,x,y,z,error_deg\n" : "view,w,x,y,z\n");
}

void write_estimate(std::uint64_t view, ViewEstimate&& out, const std::optional<Quaternion>& truth, bool json) {
  const Quaternion& q = out.q;
  const double error = truth ? angular_distance_deg(q, *truth) : 0.0;
  if (json) {
    nlohmann::ordered_json j;
    j["view"] = view;
    j["w"] = q.w;
    j["x"] = q.x;
    j["y"] = q.y;
    j["z"] = q.z;
    if (truth) j["error_deg"] = error;
    j["log_density"] = std::move(out.log_density);
    j["summary"] = std::move(out.summary);
    write_stdout(j.dump() + "\n");
  } else {
    std::string line = std::to_string(view) + "," + format17(q.w) + "," + format17(q.x) + "," + format17(q.y) + "," +
                       format17(q.z);
    if (truth) line += "," + format17(error);
    write_stdout(line + "\n");
  }
}

}  // namespace bmm::cli::fuse
