// A control loop as robot code embeds bmm, built against the installed package: both filters over a
// recorded view-classification sequence, one camera frame per row, the MAP estimate after each frame.
// Usage: consumer DIRECTIONS.csv VIEWS.csv (e.g. docs/cli-examples/dirs6.csv and views.csv, formats in
// docs/formats.md). Exits 1 if the two filters' final estimates are more than 2 degrees apart.
#include <bmm/engine/filters.hpp>
#include <bmm/io/sequence.hpp>
#include <bmm/models/map_estimate.hpp>
#include <bmm/models/measurement_models.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: consumer DIRECTIONS.csv VIEWS.csv\n");
    return 2;
  }
  try {
    // The object's training directions (object frame, e.g. the paper's 28 views) and the recorded
    // frames: per frame the camera orientation and the classifier's probabilities of the directions.
    bmm::ViewModelOptions vo;
    vo.directions = bmm::io::read_directions_csv(argv[1]);
    const bmm::ViewClassificationModel model(vo);  // view classification, free rotation about each axis
    const bmm::io::ViewSequence frames = bmm::io::read_view_sequence_csv(argv[2]);

    bmm::SmcOptions o;             // 100k particles, systematic resampling, sample-consensus fit, exact sampler
    o.threads = 2;                 // its own oneTBB arena; or o.arena = &host_arena to share the host's
    bmm::SmcFilter smc(o);         // validates the options, allocates every buffer once, starts its threads
    bmm::MultiplyReduceFilter mr;  // N_max 10, Runnalls reduction, exact product weights
    bmm::BinghamMixture z;         // the measurement mixture, rebuilt in place each frame
    bmm::MapEstimator map;         // 50k samples + refinement, buffers reused

    bmm::Quaternion q_smc, q_mr;
    for (std::size_t t = 0; t < frames.size(); ++t) {  // one camera frame
      model.measurement_mixture(frames.cameras[t], frames.probabilities_of(t), z);
      const bmm::StepSummary& s = smc.step(z);  // s.seconds, per-stage times, ESS, threads used
      mr.step(z);
      const std::uint64_t frame_seed = frames.views[t];  // any seed; the same seed, the same estimate
      q_smc = map.estimate(smc.posterior(), frame_seed).mode;
      q_mr = map.estimate(mr.posterior(), frame_seed).mode;
      std::printf("frame %llu: SMC (%.4f, %.4f, %.4f, %.4f) ESS %.0f, M+R (%.4f, %.4f, %.4f, %.4f)\n",
                  static_cast<unsigned long long>(frames.views[t]), q_smc.w, q_smc.x, q_smc.y, q_smc.z,
                  s.effective_sample_size, q_mr.w, q_mr.x, q_mr.y, q_mr.z);
    }
    return bmm::angular_distance_deg(q_smc, q_mr) <= 2 ? 0 : 1;
  } catch (const std::exception& e) {  // a file that cannot be read, or bad input (what and where)
    std::fprintf(stderr, "consumer: error: %s\n", e.what());
    return 2;
  }
}
