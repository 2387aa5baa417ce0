#pragma once
// One simulated catch on the plant, shared by `retro sim`, `retro sweep`, `retro tune` and `retro replay`:
// the closed-loop run through the lockstep runner and the per-throw summary. The configuration is
// catch_config.hpp, the trace format trace_csv.hpp, the trace plot trace_plot.hpp.
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "retro/control/catching_controller.hpp"
#include "retro/control/ddp_catch_planner.hpp"
#include "retro/sim/ball_throw.hpp"
#include "retro/sim/lockstep_runner.hpp"
#include "retro/sim/scenario.hpp"
#include "retro_tools/catch_config.hpp"
#include "retro_tools/trace_csv.hpp"

namespace retro::tools {

// The true intercept for the oracle: the controller's intercept rule applied to the exact ball state
// (release position and velocity, integrated by the same drag model) at the time tracking starts.
[[nodiscard]] control::Intercept<double> true_intercept(const CatchConfig& cfg, const sim::BallThrow& t);

// The set-up every closed-loop run shares (run_catch, retro timing): the controller configured for
// `method` with the config's settings and intercept rule and a tracker whose ball model is the plant's
// ball (the oracle also gets the true intercept). False when the settings are invalid (the controller
// is then in safe_stop with invalid_settings).
template <typename Controller>
[[nodiscard]] bool configure_catch_controller(Controller& controller, const CatchConfig& cfg, control::Method method,
                                              const sim::BallThrow& ball_throw) {
  control::ControllerSettings<double> cs = cfg.controller;
  cs.method = method;
  belief::BallTrackerModel<double> tm = cfg.tracker;
  tm.ball = sim::belief_ball_params(cfg.sim.plant.ball);
  if (!controller.configure(cs, cfg.intercept, tm)) return false;
  if (method == control::Method::oracle) controller.set_oracle_intercept(true_intercept(cfg, ball_throw));
  return true;
}

// The simulation configuration of a run: cfg.sim at the controller's control period.
[[nodiscard]] sim::SimConfig catch_sim_config(const CatchConfig& cfg);

// How the controller reaches the plant in run_catch.
enum class ArmBackend : std::uint8_t {
  direct = 0,  // the lockstep runner's SimArm (joint sensor model: sim.joints)
  can,         // hardware in the loop: CANopen master -> in-memory CAN bus -> seven simulated CiA 402 drives
               // -> the same plant (retro::sim::CanLockstepArm; CSP or CST from controller.command_interface)
  socketcan,   // the same over two SocketCAN sockets on a kernel CAN interface (vcan0; SocketCanLockstepLink)
};

// The backend with its CAN options. Converts from an ArmBackend (the defaults below).
struct ArmRoute {
  ArmRoute(ArmBackend b = ArmBackend::direct) : backend(b) {}  // NOLINT(google-explicit-constructor): on purpose
  ArmBackend backend = ArmBackend::direct;
  std::string can_interface = "vcan0";  // socketcan: the interface (it must carry no other traffic)
  bool can_fd = false;                  // can, socketcan: the CAN FD PDO layout (TPDO1 carries position,
                                        // velocity and torque in one 16-byte frame with BRS; TPDO2 off)
};

// What the CAN path did (ArmBackend::can only).
struct CanSummary {
  std::string mode;                 // "csp" (position) or "cst" (torque)
  std::string transport;            // "memory" or "socketcan:<interface>"
  bool fd = false;                  // the CAN FD PDO layout (ArmRoute::can_fd)
  bool operation_enabled = false;   // every drive reported operation enabled
  double enabled_at_s = -1;         // when the master first reported the arm enabled (-1: never)
  std::uint64_t cycles = 0;         // master cycles (= ticks)
  std::uint64_t frames = 0;         // frames on the bus, start-up included
  std::uint64_t payload_bytes = 0;
  std::uint64_t dropped = 0;        // frames lost: a full in-memory queue, or kernel receive-queue overflows
  std::uint64_t timeouts = 0;       // socketcan: receives that gave up waiting for the other end's frames
  double frames_per_cycle = 0;      // while enabled
  double bus_load = 0;              // while enabled: wire time / time at 1 Mbit/s (FD: data phase 5 Mbit/s) (1.0 = 100 %)
  double bus_load_worst = 0;        // the same with worst-case bit stuffing
  std::uint64_t trips = 0;
  std::string trip_reason = "none";
  std::uint64_t limited_commands = 0;   // commands the master's limiter or unit conversion changed
  std::uint64_t rejected_commands = 0;  // write() calls the master refused
  std::uint64_t missed_syncs = 0;
  std::uint64_t malformed_frames = 0;
};

struct ThrowSummary {
  std::string scenario;
  std::string method;
  bool caught = false;
  double miss_distance_m = 0;    // closest TCP-to-ball distance of the ball's path (plant truth; sub-tick, linear)
  double intercept_time_s = 0;   // the controller's final intercept time (0 if none)
  std::uint32_t adjustments = 0;
  std::uint32_t replans = 0;
  double tick_us_median = 0;
  double tick_us_max = 0;
  double compute_ms_total = 0;   // sum of all tick compute times
  std::optional<double> regret;  // cost - oracle cost (same cost function), when the oracle was run
  std::optional<double> control_cost_difference;
  double cost = 0;               // executed cost under the true target (see run_catch)
  double control_cost = 0;       // its control-effort part
  std::string status;            // how the run ended (runner status, or the controller fault)
  std::string controller_state;  // the controller's final state
  double relative_speed_mps = 0; // ball speed relative to the TCP at the closest approach
  // What the arm did, from the measured joint state over the whole run (the controller's reflex monitor,
  // control/reflexes.hpp): peaks of the TCP and elbow speed, of |qd_i| / qd_max_i and |tau_i| / tau_max_i,
  // of the tracking error and of the collision observer's external-torque estimate.
  double peak_tcp_speed_mps = 0;
  double peak_elbow_speed_mps = 0;
  double peak_joint_velocity_fraction = 0;
  double peak_joint_torque_fraction = 0;
  double peak_tracking_error_rad = 0;
  double peak_external_torque_nm = 0;
  std::optional<CanSummary> can; // ArmBackend::can: the bus side of the run
};

// The Panda's published limits the executed motion is judged against: 1.7 m/s Cartesian translation
// (Franka's datasheet; used for the elbow as well), and the joint velocity and torque limits.
inline constexpr double kPandaCartesianSpeedLimitMps = 1.7;
// True when the run's peaks stayed inside those limits (TCP and elbow speed, joint velocity and torque).
[[nodiscard]] bool within_panda_limits(const ThrowSummary& s);

// One closed-loop throw. Cost: J = integral of r/2 |qdd_cmd|^2 dt over the run up to the intercept
// time (the control effort, control_cost) + the catch problem's terminal cost on the measured joint
// state at the controller's intercept time against the TRUE ball position and hand velocity then.
// `trace` (optional) receives one row per tick. Never throws for bad input: status says what failed.
// `backend`: the same controller, runner, plant, camera and random stream either way; over CAN the
// master's start-up and the drives' power sequence come first (the plant is braked until every drive is
// operation enabled), and the status also names a trip (", trip <reason>"). ArmBackend::socketcan runs
// the bus over route.can_interface (a SocketCAN interface this process may open, such as vcan0); when it
// cannot be opened the status is "invalid_argument: <interface>: <CanStatus>" and nothing runs. The planner has
// cfg.horizon_steps knots (an unsupported value: status "invalid_settings: planner.horizon_steps ...").
ThrowSummary run_catch(const CatchConfig& cfg, const sim::BallThrow& ball_throw, std::uint64_t seed,
                       control::Method method, const std::string& scenario_name, std::vector<TraceRow>* trace,
                       const ArmRoute& route = ArmBackend::direct);

}  // namespace retro::tools
