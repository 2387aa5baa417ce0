#include "retro/sim/lockstep_runner.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>

namespace retro::sim {

using retro::hal::Nanoseconds;
using retro::hal::Status;

JointVector panda_ready_pose() {
  constexpr double pi = std::numbers::pi;
  JointVector q;
  q << 0.0, -pi / 4, 0.0, -3 * pi / 4, 0.0, pi / 2, pi / 4;
  return q;
}

namespace {

// CSV trace writer: shortest round-trip decimal for every double (std::to_chars), so a trace holds the
// exact bits of the run; written to <path>.tmp and renamed on close.
class TraceWriter {
 public:
  bool open(const std::string& path, std::string& error) {
    path_ = path;
    tmp_ = path + ".tmp";
    out_.open(tmp_, std::ios::out | std::ios::trunc | std::ios::binary);
    if (!out_) {
      error = "cannot open trace file '" + tmp_ + "' for writing";
      return false;
    }
    line_.reserve(2048);
    line_ = "t_s";
    auto cols = [&](const char* base, int n) {
      for (int i = 0; i < n; ++i) {
        line_ += ',';
        line_ += base;
        line_ += std::to_string(i);
      }
    };
    cols("q", 7);
    cols("qd", 7);
    cols("tau_act", 7);
    line_ += ",cmd_mode";
    cols("cmd", 7);
    line_ += ",arm_state,ball_phase,ball_x,ball_y,ball_z,ball_vx,ball_vy,ball_vz";
    line_ += ",obs_seq,obs_stamp_s,obs_valid,obs_x,obs_y,obs_z,ctrl_code,ctrl_name\n";
    out_ << line_;
    return static_cast<bool>(out_);
  }
  void num(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    line_ += ',';
    line_.append(buf, r.ptr);
  }
  void integer(long long v) {
    line_ += ',';
    line_ += std::to_string(v);
  }
  void text(const std::string& s) {
    line_ += ',';
    for (char c : s) line_ += (c == ',' || c == '\n' || c == '\r') ? '_' : c;
  }
  void row(double t, const PlantState& s, const SimArm& arm, const SimBallSensor& cam, const ControllerState& cs) {
    line_.clear();
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, t);
    line_.append(buf, r.ptr);
    for (int i = 0; i < 7; ++i) num(s.q(i));
    for (int i = 0; i < 7; ++i) num(s.qd(i));
    for (int i = 0; i < 7; ++i) num(s.tau_act(i));
    text(retro::hal::to_string(arm.last_command().mode));
    for (int i = 0; i < 7; ++i) num(arm.last_command().value(i));
    text(retro::hal::to_string(arm.state()));
    text(to_string(s.ball_phase));
    for (int i = 0; i < 3; ++i) num(s.ball_position_m(i));
    for (int i = 0; i < 3; ++i) num(s.ball_velocity_mps(i));
    const auto& o = cam.latest();
    integer(cam.has_latest() ? static_cast<long long>(o.sequence) : -1);
    num(retro::hal::to_seconds(o.stamp));
    integer(o.valid ? 1 : 0);
    for (int i = 0; i < 3; ++i) num(o.position_m(i));
    integer(cs.code);
    text(cs.name);
    line_ += '\n';
    out_ << line_;
  }
  bool close(std::string& error) {
    out_.flush();
    const bool good = static_cast<bool>(out_);
    out_.close();
    if (!good) {
      error = "writing trace file '" + tmp_ + "' failed";
      std::remove(tmp_.c_str());
      return false;
    }
    if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
      error = "cannot rename '" + tmp_ + "' to '" + path_ + "'";
      return false;
    }
    return true;
  }
  bool good() const { return static_cast<bool>(out_); }

 private:
  std::string path_, tmp_, line_;
  std::ofstream out_;
};

std::string first_error(const SimConfig& c) {
  if (auto e = validate_config(c.plant); !e.empty()) return e;
  if (auto e = validate_config(c.joints); !e.empty()) return e;
  if (auto e = validate_config(c.camera); !e.empty()) return e;
  if (c.control_period <= 0) return "control_period must be > 0";
  return {};
}

}  // namespace

LockstepRunner::LockstepRunner(const SimConfig& config)
    : config_(config),
      config_error_(first_error(config)),
      rng_(config.seed),
      plant_([&] {
        PlantConfig p = config.plant;
        p.actuator.command_period_s = retro::hal::to_seconds(config.control_period);
        return p;
      }()),
      arm_(plant_, rng_, config.joints, config.control_period),
      camera_(rng_, config.camera),
      clock_(0) {
  clock_.set_advancer([this](Nanoseconds deadline) { return advance_world_to(deadline); });
}

std::string LockstepRunner::reset(const JointVector& q0, const std::optional<BallThrow>& ball_throw,
                                  std::optional<std::uint64_t> seed) {
  ready_ = false;
  if (!config_error_.empty()) return "invalid simulation config: " + config_error_;
  if (!q0.allFinite()) return "reset: initial joint position is not finite";
  rng_.reseed(seed ? *seed : config_.seed);
  clock_.reset(0);
  arm_.reset();
  camera_.reset();
  if (plant_.reset(q0, JointVector::Zero(), plant_.gravity_torque(q0), 0.0) != PlantStatus::ok)
    return plant_.message();
  if (ball_throw) {
    if (plant_.set_throw(*ball_throw) != PlantStatus::ok) return plant_.message();
  }
  ready_ = true;
  return {};
}

Status LockstepRunner::advance_world_to(Nanoseconds t) {
  if (!ready_) return Status::not_ready;
  if (t < clock_.now()) return Status::overrun;
  // Stop at every camera exposure in (now, t].
  while (camera_.next_exposure() <= t) {
    const Nanoseconds te = camera_.next_exposure();
    if (te >= clock_.now()) {
      last_plant_status_ = plant_.advance_to(retro::hal::to_seconds(te));
      if (last_plant_status_ != PlantStatus::ok) return Status::fault;
      clock_.set_time(te);
    }
    camera_.capture(plant_.state());
  }
  last_plant_status_ = plant_.advance_to(retro::hal::to_seconds(t));
  if (last_plant_status_ != PlantStatus::ok) return Status::fault;
  clock_.set_time(t);
  return Status::ok;
}

RunResult LockstepRunner::run(retro::hal::PeriodicTask& task, const RunOptions& options) {
  RunResult result;
  auto finish = [&](RunStatus st, std::string msg) {
    result.status = st;
    result.message = std::move(msg);
    result.end_time_s = plant_.time_s();
    result.events = plant_.events();
    result.stats = plant_.stats();
    for (const auto& e : result.events)
      if (e.kind == EventKind::ball_caught) result.caught = true;
    return result;
  };
  if (!ready_) return finish(RunStatus::invalid_argument, "run: reset() has not succeeded");
  if (!std::isfinite(options.duration_s) || options.duration_s < 0.0)
    return finish(RunStatus::invalid_argument, "run: duration_s must be finite and >= 0");
  if (options.trace_every < 1) return finish(RunStatus::invalid_argument, "run: trace_every must be >= 1");

  TraceWriter trace;
  std::string error;
  const bool tracing = !options.trace_path.empty();
  if (tracing && !trace.open(options.trace_path, error)) return finish(RunStatus::trace_error, error);

  const Nanoseconds period = config_.control_period;
  const Nanoseconds t_limit = clock_.now() + retro::hal::from_seconds(options.duration_s);
  std::size_t seen_events = plant_.events().size();
  RunStatus status = RunStatus::time_limit;
  std::string message = "duration reached";
  ControllerState cs;

  for (;;) {
    // Tick on the next period boundary at or after now.
    Nanoseconds now = clock_.now();
    if (now % period != 0) now += period - (now % period);
    if (now > t_limit) break;
    if (advance_world_to(now) != Status::ok) {
      status = RunStatus::plant_failure;
      break;
    }
    arm_.sample(now);
    camera_.deliver(now);
    const retro::hal::TickOutcome outcome = task.tick(now);
    ++result.ticks;
    if (tracing && (result.ticks - 1) % options.trace_every == 0) {
      if (options.controller_state) cs = options.controller_state();
      trace.row(static_cast<double>(now) / 1e9, plant_.state(), arm_, camera_, cs);
    }
    if (outcome == retro::hal::TickOutcome::finished) {
      status = RunStatus::task_finished;
      message = "the task finished";
      break;
    }
    if (outcome == retro::hal::TickOutcome::safe_stopped) {
      status = RunStatus::task_safe_stopped;
      message = "the task stopped safely";
      break;
    }
    if (now + period > t_limit) break;
    if (advance_world_to(now + period) != Status::ok) {
      status = RunStatus::plant_failure;
      break;
    }
    bool stop = false;
    for (; seen_events < plant_.events().size(); ++seen_events) {
      const PlantEvent& e = plant_.events()[seen_events];
      char buf[128];
      std::snprintf(buf, sizeof buf, "%s at t = %.6f s (index %d)", to_string(e.kind), e.time_s, e.index);
      if (e.kind == EventKind::ball_caught && options.stop_on_catch) {
        status = RunStatus::ball_caught;
      } else if (e.kind == EventKind::ball_floor && options.stop_on_ball_floor) {
        status = RunStatus::ball_landed;
      } else if ((e.kind == EventKind::link_floor || e.kind == EventKind::link_base) && options.stop_on_link_collision) {
        status = RunStatus::link_collision;
      } else if ((e.kind == EventKind::joint_lower_limit || e.kind == EventKind::joint_upper_limit) &&
                 options.stop_on_joint_limit) {
        status = RunStatus::joint_limit;
      } else {
        continue;
      }
      message = buf;
      stop = true;
      break;
    }
    if (stop) break;
  }

  if (status == RunStatus::plant_failure) {
    result.plant_status = last_plant_status_;
    message = "plant failure: " + plant_.message();
    if (config_.joints.fault_on_plant_failure) arm_.set_fault(0x5000);  // CiA 301: device hardware
    task.on_abort();
  }
  if (tracing) {
    if (!trace.close(error) && status != RunStatus::plant_failure) {
      return finish(RunStatus::trace_error, error);
    }
  }
  return finish(status, message);
}

}  // namespace retro::sim
