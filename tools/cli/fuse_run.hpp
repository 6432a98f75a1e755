#pragma once
// bmm fuse's run: the measurement sequence fused view by view, each view's MAP estimate handed to
// a sink as soon as it is known. The command (fuse.cpp) writes them to standard output; the Python
// package's bmm.fuse collects them, so both give the same bits for the same arguments.
#include "fuse_setup.hpp"
#include "fuse_writers.hpp"

#include "bmm/kernels/quaternion.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace bmm::cli::fuse {

/// Where the run's output goes, in this order: note() for each note (e.g. a renormalized --alpha),
/// begin() once everything is set up (nothing before it for a bad setup), estimate() per view.
class FuseSink {
 public:
  virtual ~FuseSink() = default;
  virtual void note(const std::string& text) = 0;
  /// `truth`: the estimates come with a true orientation (--truth or --truth-file).
  virtual void begin(bool truth) = 0;
  virtual void estimate(std::uint64_t view, ViewEstimate&& out, const std::optional<Quaternion>& truth) = 0;
};

/// Runs bmm fuse with `args` (`sequence_text`, if given, instead of reading `args.sequence`). Throws
/// std::invalid_argument (or io::Error) for a bad setup or input before begin(), and
/// std::runtime_error("view V: ...") for a failure while fusing view V: the estimates before it
/// have reached the sink.
void run_fuse(const FuseArgs& args, FuseSink& sink, const std::optional<std::string>& sequence_text = std::nullopt);

}  // namespace bmm::cli::fuse
