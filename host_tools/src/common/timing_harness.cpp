// Worst-case timing harness (see retro_tools/timing_harness.hpp).
#include "retro_tools/timing_harness.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <iterator>

#include "retro/hal/controller_task.hpp"
#include "retro/model/panda.hpp"
#include "retro/sim/lockstep_runner.hpp"
#include "retro/sim/sim_random.hpp"

namespace retro::tools {

using TimingPlanner = control::DdpCatchPlanner<double, kDefaultCatchHorizon>;
using TimingController =
    control::CatchingController<TimingPlanner, model::ArmModel<double>, model::ArmData<double>>;

namespace {

std::int64_t steady_now_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::int64_t thread_cpu_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// ControllerTask reads its clock exactly twice per controller tick (before and after
// CatchingController::tick): the steady clock for its compute time, and on the side the thread CPU time
// of the same interval (the CPU interval encloses the steady one).
thread_local bool t_in_tick = false;
thread_local std::int64_t t_cpu_begin = 0;
thread_local std::int64_t t_cpu_last = 0;
std::int64_t steady_and_cpu_ns() noexcept {
  if (!t_in_tick) {
    t_in_tick = true;
    t_cpu_begin = thread_cpu_ns();
    return steady_now_ns();
  }
  const std::int64_t s = steady_now_ns();
  t_cpu_last = thread_cpu_ns() - t_cpu_begin;
  t_in_tick = false;
  return s;
}

// Wider than the plant's default distribution: targets to the edge of the intercept region and short
// flights (large accelerations: the command limits saturate).
sim::ThrowDistribution worst_distribution() {
  sim::ThrowDistribution d;
  d.release_min_m = Eigen::Vector3d(2.2, -0.8, 0.9);
  d.release_max_m = Eigen::Vector3d(3.6, 0.8, 1.8);
  d.target_min_m = Eigen::Vector3d(0.3, -0.45, 0.3);
  d.target_max_m = Eigen::Vector3d(0.75, 0.45, 0.85);
  d.flight_time_min_s = 0.55;
  d.flight_time_max_s = 1.1;
  return d;
}

}  // namespace

std::vector<TimingThrow> make_timing_throws(const CatchConfig& base, bool worst, int throws, std::uint64_t seed,
                                            std::optional<control::Method> only) {
  using control::Method;
  std::vector<TimingThrow> out;
  if (throws <= 0) return out;
  out.reserve(static_cast<std::size_t>(throws));
  sim::SimRandom rng(seed);
  const sim::ThrowDistribution dist = worst ? worst_distribution() : sim::ThrowDistribution{};
  const std::vector<Method> nominal_methods = {Method::oracle, Method::multi_run_ddp, Method::warm_start_mpc,
                                               Method::retro_paper, Method::retro_sensitivity};
  const std::vector<Method> worst_methods = {Method::multi_run_ddp, Method::warm_start_mpc, Method::retro_paper,
                                             Method::retro_sensitivity};
  const std::vector<Method>& methods = worst ? worst_methods : nominal_methods;
  // shift, burst and stiff set lambda = 0 (every frame reacts); hard keeps the config's lambda and its
  // triggers, with only the hard throws: the worst ticks of nominal runs come from the real trigger logic
  // (such as a multi-run re-plan swap), which lambda = 0 bypasses.
  static const char* const kProfiles[] = {"shift", "burst", "stiff", "hard"};
  constexpr std::size_t kProfileCount = std::size(kProfiles);
  for (int i = 0; i < throws; ++i) {
    TimingThrow t;
    t.cfg = base;
    t.seed = seed + static_cast<std::uint64_t>(i);
    t.ball_throw = sim::sample_throw(dist, base.sim.plant.ball, rng);
    const auto m = static_cast<std::size_t>(i) % methods.size();
    t.method = only ? *only : methods[m];
    if (!worst) {
      t.profile = "nominal";
    } else {
      // every method meets every profile: the profile advances once per round of methods
      const std::size_t p = (static_cast<std::size_t>(i) / (only ? 1 : methods.size())) % kProfileCount;
      t.profile = kProfiles[p];
      auto& c = t.cfg;
      if (p < 3) c.controller.kl_threshold = 0.0;
      if (p == 0) {
        c.sim.camera.noise_std_m = 0.01;
        c.sim.camera.outlier_probability = 0.05;
        c.sim.camera.outlier_std_m = 0.3;
        c.sim.camera.dropout_probability = 0.05;
      } else if (p == 1) {
        c.sim.camera.rate_hz = 8000.0;
      } else if (p == 2) {
        c.planner.weights.position *= 100.0;
        c.planner.weights.acceleration *= 0.01;
        c.planner.weights.joint_box *= 100.0;
        c.planner.weights.velocity_box *= 100.0;
        c.planner.ddp.regularisation_initial = 0.0;
        c.planner.ddp.regularisation_min = 0.0;
      }
    }
    out.push_back(std::move(t));
  }
  return out;
}

// ---- TimingRig ---------------------------------------------------------------------------------------------
struct TimingRig::Impl {
  model::ArmModel<double> arm = model::make_panda<double>();
  model::ArmData<double> data{};
  std::unique_ptr<TimingPlanner> planner;
  std::unique_ptr<TimingController> controller;
  std::unique_ptr<sim::LockstepRunner> runner;
  std::optional<hal::ControllerTask<TimingController>> task;
};

TimingRig::TimingRig() : impl_(std::make_unique<Impl>()) {}
TimingRig::~TimingRig() = default;

std::string TimingRig::reset(const TimingThrow& t, std::uint32_t throw_index, NowFn now_ns) {
  done_ = true;
  ran_ = false;
  k_ = 0;
  last_ = TimingTick{};
  status_.clear();
  throw_index_ = throw_index;
  prev_state_ = static_cast<std::uint8_t>(control::ControllerState::idle);
  seen_events_ = 0;
  Impl& w = *impl_;
  const CatchConfig& cfg = t.cfg;
  // The harness times the firmware's T only (one instantiation; see kCatchHorizons): refuse another
  // rather than time a different planner than the config names.
  if (cfg.horizon_steps != kDefaultCatchHorizon)
    return "invalid_settings: retro timing runs at planner.horizon_steps " + std::to_string(kDefaultCatchHorizon);
  // As run_catch (catch_sim.cpp) builds a throw: the same objects, settings and tracker model.
  w.task.reset();
  w.controller.reset();
  w.planner = std::make_unique<TimingPlanner>(w.arm);
  w.planner->configure(cfg.planner);
  w.controller = std::make_unique<TimingController>(*w.planner, w.arm, w.data);
  if (!configure_catch_controller(*w.controller, cfg, t.method, t.ball_throw)) return "invalid_settings";
  const sim::SimConfig sc = catch_sim_config(cfg);
  w.runner = std::make_unique<sim::LockstepRunner>(sc);
  const std::string err = w.runner->reset(cfg.controller.q_home, t.ball_throw, t.seed);
  if (!err.empty()) return "invalid_argument: " + err;
  w.task.emplace(*w.controller, w.runner->arm(), w.runner->ball_sensor(), w.runner->clock(),
                 now_ns != nullptr ? now_ns : &steady_and_cpu_ns);
  own_clock_ = now_ns == nullptr;
  t_in_tick = false;
  period_ = sc.control_period;
  t_limit_ = w.runner->clock().now() + hal::from_seconds(cfg.duration_s);
  seen_events_ = w.runner->plant().events().size();
  done_ = false;
  status_ = "running";
  return "";
}

bool TimingRig::step() {
  if (done_) return false;
  Impl& w = *impl_;
  sim::LockstepRunner& r = *w.runner;
  hal::Nanoseconds now = r.clock().now();
  if (now % period_ != 0) now += period_ - (now % period_);
  if (now > t_limit_) {
    done_ = true;
    status_ = "time_limit";
    return false;
  }
  if (r.advance_world_to(now) != hal::Status::ok) {
    done_ = true;
    status_ = "plant_failure";
    return false;
  }
  r.sim_arm().sample(now);
  r.sim_ball_sensor().deliver(now);
  const control::ControllerStats before = w.controller->stats();
  const double reg_before = w.planner->solution().regularisation;
  const int sol_iter_before = w.planner->solution().backward_passes;
  const hal::TickOutcome outcome = w.task->tick(now);
  const control::ControllerStats& after = w.controller->stats();
  ran_ = after.ticks != before.ticks;
  last_ = TimingTick{};
  last_.throw_index = throw_index_;
  last_.tick = k_;
  if (ran_) {
    const auto& out = w.task->last_output();
    last_.ns = w.task->last_compute_ns();
    last_.cpu_ns = own_clock_ ? t_cpu_last : 0;
    const auto planning = static_cast<std::uint8_t>(control::ControllerState::planning);
    const std::uint8_t entry = prev_state_;
    const auto exit_state = static_cast<std::uint8_t>(out.state);
    last_.state = entry == planning ? planning : exit_state;
    prev_state_ = exit_state;
    std::uint8_t f = 0;
    if (out.limit_active) f |= timing_flag::limit;
    const double reg_after = w.planner->solution().regularisation;
    if (reg_after > reg_before && w.planner->solution().backward_passes != sol_iter_before) f |= timing_flag::escalation;
    if (after.adjustments != before.adjustments) f |= timing_flag::adjustment;
    if (after.replans != before.replans) f |= timing_flag::replan;
    if (after.kl_triggers != before.kl_triggers) f |= timing_flag::kl_trigger;
    if (!out.value.allFinite() || !out.q_cmd.allFinite()) f |= timing_flag::non_finite;
    // begin() resets the pass counter; the first plan's begin is the entry into planning
    if (w.planner->solution().backward_passes < sol_iter_before || (entry != planning && exit_state == planning))
      f |= timing_flag::solve_begun;
    last_.flags = f;
    last_.observations = static_cast<std::uint8_t>(std::min<std::uint32_t>(after.observations - before.observations, 255));
  }
  ++k_;
  if (outcome == hal::TickOutcome::finished) {
    done_ = true;
    status_ = "task_finished";
    return true;
  }
  if (outcome == hal::TickOutcome::safe_stopped) {
    done_ = true;
    status_ = std::string("safe_stop:") + control::to_string(w.controller->fault());
    return true;
  }
  if (now + period_ > t_limit_) {
    done_ = true;
    status_ = "time_limit";
    return true;
  }
  if (r.advance_world_to(now + period_) != hal::Status::ok) {
    done_ = true;
    status_ = "plant_failure";
    return true;
  }
  const auto& ev = r.plant().events();
  for (; seen_events_ < ev.size(); ++seen_events_) {
    if (ev[seen_events_].kind == sim::EventKind::ball_floor) {  // run_catch: stop_on_ball_floor
      done_ = true;
      status_ = "ball_landed";
      break;
    }
  }
  return true;
}

const control::TickOutput<double>& TimingRig::last_output() const noexcept { return impl_->task->last_output(); }
control::ControllerState TimingRig::state() const noexcept { return impl_->controller->state(); }
const control::ControllerStats& TimingRig::stats() const noexcept { return impl_->controller->stats(); }

// ---- statistics ---------------------------------------------------------------------------------------------
StateTiming state_timing(std::vector<TimingTick>& v, bool cpu) {
  StateTiming s;
  s.count = v.size();
  if (v.empty()) return s;
  if (cpu)
    for (auto& t : v) std::swap(t.ns, t.cpu_ns);  // order by the CPU time (swapped back below)
  std::sort(v.begin(), v.end(), [](const TimingTick& a, const TimingTick& b) { return a.ns < b.ns; });
  auto rank = [&](double p) {
    // nearest rank: the smallest value with at least p of the samples at or below it
    auto k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    if (k < 1) k = 1;
    if (k > v.size()) k = v.size();
    return v[k - 1].ns;
  };
  s.min = v.front().ns;
  s.median = rank(0.5);
  s.p99 = rank(0.99);
  s.p999 = rank(0.999);
  s.max = v.back().ns;
  s.max_throw = v.back().throw_index;
  s.max_tick = v.back().tick;
  double sum = 0;
  for (const auto& t : v) sum += static_cast<double>(t.ns);
  s.mean = sum / static_cast<double>(v.size());
  if (cpu)
    for (auto& t : v) std::swap(t.ns, t.cpu_ns);
  return s;
}

std::int64_t LogHistogram::lower_ns(int bin) noexcept {
  if (bin <= 0) return 0;
  static constexpr std::int64_t kSteps[3] = {1, 2, 5};
  std::int64_t decade = 1000;  // 1 us
  const int i = bin - 1;
  for (int d = 0; d < i / 3; ++d) decade *= 10;
  return decade * kSteps[i % 3];
}

void LogHistogram::add(std::int64_t ns) noexcept {
  int b = kBins - 1;
  while (b > 0 && ns < lower_ns(b)) --b;
  ++count[static_cast<std::size_t>(b)];
}

}  // namespace retro::tools
