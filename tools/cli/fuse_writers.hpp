#pragma once
// bmm fuse: its output, one line per view on standard output (written and flushed at once), as CSV
// `view,w,x,y,z[,error_deg]` or as a JSON line with the log posterior density and the step summary.
#include "fuse_setup.hpp"

#include "bmm/engine/filters.hpp"
#include "bmm/kernels/quaternion.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace bmm::cli::fuse {

/// One view's output: the estimate, the log posterior density there (null for raw and average) and
/// the step summary.
struct ViewEstimate {
  Quaternion q;
  nlohmann::ordered_json log_density;
  nlohmann::ordered_json summary;
};

/// The summary of a filter step (the stage times the filter does not have are null); with
/// `predict_seconds` (a moving object) also the time of the prediction before the step.
nlohmann::ordered_json summary_json(const StepSummary& s, FilterKind filter, double map_seconds,
                                    std::optional<double> predict_seconds = std::nullopt);
// The summary of a baseline step: the same keys as the filters', those it has no counterpart for
// null (no mixture, no thread arena: threads_requested null, threads_used 1).
nlohmann::ordered_json baseline_summary_json(std::size_t step, double seconds, std::optional<double> map_seconds);

/// `v` with 17 significant digits: parses back to the same double (the CSV lines; bmm.fuse's arrays).
std::string format17(double v);

/// The CSV header (nothing for JSON lines).
void write_header(bool json, bool truth);
/// The line of one view; error_deg, the angle to `truth` in degrees, when it is given.
void write_estimate(std::uint64_t view, ViewEstimate&& out, const std::optional<Quaternion>& truth, bool json);

}  // namespace bmm::cli::fuse
