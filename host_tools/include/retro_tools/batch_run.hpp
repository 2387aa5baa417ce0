#pragma once
// Many simulated catches at once, shared by `retro sweep` and `retro tune`: the randomized throws of
// `retro sim --random`, one configuration value set through the config parser, and a thread pool that
// runs run_catch() jobs. run_catch builds its whole world per call (arm model, planner, controller,
// CVODE plant with its own SUNContext, seeded generator) and the code it runs has no mutable statics,
// so jobs share only read-only inputs: results do not depend on the number of threads (checked by
// SweepCommand.SameTableForAnyJobsAndForMergedShards; docs/tools.md has the ThreadSanitizer run).
#include <atomic>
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
  const CatchConfig* cfg = nullptr;  // read-only while the batch runs (nullptr: the run fails, "no configuration")
  sim::BallThrow ball_throw;
  std::uint64_t seed = 0;
  control::Method method = control::Method::retro_sensitivity;
  std::string name;
};

// A run that threw (run_catch does not throw for bad input; this is for what it cannot foresee, such as
// an allocation failure): its row says so. status is "run_failed: <what>", the measurements are zero.
[[nodiscard]] ThrowSummary failed_run_summary(const BatchJob& job, const std::string& what);
// True for the status of failed_run_summary.
[[nodiscard]] bool is_failed_run(const ThrowSummary& s);

struct BatchControl {
  unsigned threads = 1;
  // When set (a signal handler may set it), no further job starts; the running ones finish and report.
  const std::atomic<bool>* stop = nullptr;
  // Called as each job ends, with its index and summary, on the worker thread that ran it, one call at a
  // time (under the batch's lock), so it may append to a file without locking of its own. Required.
  std::function<void(std::size_t job, ThrowSummary&& summary)> on_result;
  // Called on the calling thread about every 250 ms and once at the end: jobs finished so far (may be empty).
  std::function<void(std::size_t done)> progress;
};

// Runs the jobs on control.threads std::threads (job k is started before job k + 1). Returns how many
// jobs ended (all of them unless control.stop was set). Never throws: a run that throws becomes its
// failed_run_summary.
std::size_t run_batch(const std::vector<BatchJob>& jobs, const BatchControl& control);

// All jobs, out[i] the summary of job i. Empty on success, else the first failed run's
// "<name>: <what>" (out is complete either way).
[[nodiscard]] std::string run_batch(const std::vector<BatchJob>& jobs, unsigned threads,
                                    std::vector<ThrowSummary>& out);

}  // namespace retro::tools
