#pragma once
// Worst-case timing harness of `retro timing`: the real controller tick on the plant, timed
// per tick with a steady clock outside the firmware and binned per controller state.
//
// TimingRig runs one throw exactly as `retro sim` does (run_catch in catch_sim.cpp: same controller,
// planner, tracker model, lockstep runner, stop rules), but one control period per step() so that the
// caller decides the pace: as fast as possible (the histogram mode) or on the absolute deadlines of the
// real-time loop (`--rt`). `retro timing --check-equivalence` compares a rig run with run_catch's trace
// tick by tick (state and commanded position), so the two cannot drift apart unnoticed.
//
// The state bin of a tick is the state whose work it did: `planning` for every tick that began in
// planning (including the one that exported the plan and ended in executing), otherwise the state the
// tick ended in (so an adjustment or a re-plan swap counts as `adjusting`, the tick that began the first
// solve counts as `planning`).
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "retro/control/controller_types.hpp"
#include "retro/hal/clock.hpp"
#include "retro_tools/catch_sim.hpp"

namespace retro::tools {

inline constexpr int kTimingStates = 9;  // ControllerState idle..safe_stop

// Per-tick flags (TimingTick::flags).
namespace timing_flag {
inline constexpr std::uint8_t limit = 1;         // a command limit clamped the command
inline constexpr std::uint8_t escalation = 2;    // the DDP regularisation rose during the tick
inline constexpr std::uint8_t adjustment = 4;    // a RETRO adjustment was applied
inline constexpr std::uint8_t replan = 8;        // a re-solve / warm re-plan was swapped in
inline constexpr std::uint8_t kl_trigger = 16;   // the belief moved by more than lambda
inline constexpr std::uint8_t non_finite = 32;   // the command had a NaN/inf (must never happen)
inline constexpr std::uint8_t solve_begun = 64;  // a DDP solve was begun (first plan, re-solve, warm re-time)
}  // namespace timing_flag

struct TimingTick {
  std::int64_t ns = 0;          // controller tick (ControllerTask's compute time: CatchingController::tick), steady clock
  std::int64_t cpu_ns = 0;      // the same interval in thread CPU time (CLOCK_THREAD_CPUTIME_ID): without the
                                // time the thread was preempted (0 when reset() was given its own clock)
  std::uint32_t throw_index = 0;
  std::uint32_t tick = 0;       // control period index within the throw
  std::uint8_t state = 0;       // bin (ControllerState, see the top of this file)
  std::uint8_t flags = 0;       // timing_flag
  std::uint8_t observations = 0;// camera frames handed to the controller in this tick
};

// One throw of a timing campaign.
struct TimingThrow {
  std::string profile;  // nominal, shift, burst, stiff (see make_timing_throws)
  control::Method method = control::Method::retro_sensitivity;
  sim::BallThrow ball_throw;
  std::uint64_t seed = 1;
  CatchConfig cfg;
};

// The throws of a campaign. nominal: the plant's throw distribution and `base` as given, the methods in
// turn. worst: the four reacting methods in turn, each over the profiles (every profile also uses a wider
// throw distribution: targets to the edge of reach and short flights, which saturate the command limits)
//   shift  lambda = 0 (every camera frame triggers), camera noise 10 mm, 5 % outliers of 0.3 m, 5 % dropouts:
//          the largest belief shifts, an adjustment / re-solve / warm re-timing at every frame
//   burst  camera at 8 kHz: kMaxObservationsPerTick = 8 tracker updates in every tick, lambda = 0
//   stiff  a badly conditioned catch problem (w_p x 100, r / 100, box weights x 100, regularisation
//          starting at 0): backward passes fail and the regularisation escalates; lambda = 0
// `only` restricts the methods to one. Throw i has run seed `seed + i`.
[[nodiscard]] std::vector<TimingThrow> make_timing_throws(const CatchConfig& base, bool worst, int throws,
                                                          std::uint64_t seed,
                                                          std::optional<control::Method> only = std::nullopt);

// One throw, one control period per step(). Construction and reset() allocate (outside the timed part);
// step() runs what LockstepRunner::run does for one period (world to t_k, sensors sampled, task tick,
// world to t_k+1, stop events) and times only the controller's tick.
class TimingRig {
 public:
  using NowFn = std::int64_t (*)() noexcept;
  TimingRig();
  ~TimingRig();
  TimingRig(const TimingRig&) = delete;
  TimingRig& operator=(const TimingRig&) = delete;

  // New throw. `now_ns` times the controller tick (nullptr: the steady clock, and the thread CPU time of
  // the same interval into TimingTick::cpu_ns). Empty on success.
  std::string reset(const TimingThrow& t, std::uint32_t throw_index, NowFn now_ns = nullptr);
  // One control period. False when the throw had already ended (nothing was run).
  bool step();
  [[nodiscard]] bool done() const noexcept { return done_; }
  // The last step: whether the controller ran (not while the arm was still enabling), and its record.
  [[nodiscard]] bool controller_ran() const noexcept { return ran_; }
  [[nodiscard]] const TimingTick& last() const noexcept { return last_; }
  [[nodiscard]] const control::TickOutput<double>& last_output() const noexcept;
  [[nodiscard]] control::ControllerState state() const noexcept;
  [[nodiscard]] const control::ControllerStats& stats() const noexcept;
  [[nodiscard]] const std::string& end_status() const noexcept { return status_; }
  [[nodiscard]] std::uint32_t steps() const noexcept { return k_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::uint32_t k_ = 0;
  bool done_ = true;
  bool ran_ = false;
  TimingTick last_{};
  std::string status_;
  hal::Nanoseconds period_ = 1'000'000;
  hal::Nanoseconds t_limit_ = 0;
  std::uint32_t throw_index_ = 0;
  std::uint8_t prev_state_ = 0;
  bool own_clock_ = true;
  std::size_t seen_events_ = 0;
};

// Per-state order statistics (nearest rank) of tick times, ns.
struct StateTiming {
  std::uint64_t count = 0;
  std::int64_t min = 0, median = 0, p99 = 0, p999 = 0, max = 0;
  double mean = 0;
  std::uint32_t max_throw = 0, max_tick = 0;  // where the maximum happened
};
// cpu: of TimingTick::cpu_ns instead of ns. Sorts the vector.
[[nodiscard]] StateTiming state_timing(std::vector<TimingTick>& ticks_of_one_state, bool cpu = false);

// Log-scale histogram: bin 0 is [0, 1 us), then 1-2-5 steps per decade up to 1 s, then overflow.
struct LogHistogram {
  static constexpr int kBins = 20;  // [0,1) [1,2) [2,5) [5,10) ... [500ms,1s) [1s, inf)
  std::array<std::uint64_t, kBins> count{};
  static std::int64_t lower_ns(int bin) noexcept;  // lower edge of a bin
  void add(std::int64_t ns) noexcept;
};

}  // namespace retro::tools
