#pragma once
// Many simulated catches at once, shared by `retro sweep` and `retro tune`: the randomized throws of
// `retro sim --random`, one configuration value set through the config parser, and a thread pool that
// runs run_catch() jobs. run_catch builds its whole world per call (arm model, planner, controller,
// CVODE plant with its own SUNContext, seeded generator) and the code it runs has no mutable statics,
// so jobs share only read-only inputs: results do not depend on the number of threads (checked by
// SweepCommand.SameTableForAnyJobsAndForMergedShards; docs/tools.md has the ThreadSanitizer run).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "retro_tools/catch_sim.hpp"

namespace retro::tools {

// Throw i of `retro sim --random n --seed seed` (one generator seeded with `seed`, drawn in order); its
// run seed is seed + i.
[[nodiscard]] std::vector<sim::BallThrow> random_throws(const CatchConfig& cfg, std::uint64_t seed, int n);

// Sets one number of the config by its YAML path ("controller.kl_threshold", "planner.retro_paper.eta"),
// through parse_catch_config, so it gets the config file's range checks; `source` names the value in the
// message ("--kl-threshold:3:19: controller.kl_threshold: value -1 outside [0, 1e+09]"). Empty on success.
[[nodiscard]] std::string set_config_number(const std::string& source, const std::string& dotted_key, double value,
                                            CatchConfig& cfg);

struct BatchJob {
  const CatchConfig* cfg = nullptr;  // read-only while the batch runs
  sim::BallThrow ball_throw;
  std::uint64_t seed = 0;
  control::Method method = control::Method::retro_sensitivity;
  std::string name;
};

// Runs every job on `threads` std::threads; out[i] is job i's summary. progress(done, total, elapsed_s)
// is called on the calling thread about every 250 ms and once at the end (may be empty). Empty on success,
// else the first exception a run threw (out is then incomplete).
[[nodiscard]] std::string run_batch(const std::vector<BatchJob>& jobs, unsigned threads,
                                    std::vector<ThrowSummary>& out,
                                    const std::function<void(std::size_t, std::size_t, double)>& progress);

}  // namespace retro::tools
