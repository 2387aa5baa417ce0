#pragma once
// Hardware in the loop under the lockstep runner: the arm a task sees is the CANopen master
// (hal::CanopenMaster), talking over a CanLockstepLink (by default the in-memory bus; or two SocketCAN
// sockets on vcan0, SocketCanLockstepLink) to seven simulated CiA 402 drives whose joints
// are the runner's CVODE plant (PlantJoints). Ball sensor, clock and random stream stay the runner's, so
// the same controller runs against the same physics as with the runner's direct SimArm, with every joint
// value passing the CAN units (increments, increments/s, per-mille torque) and the master's limiter.
//
// One control period k under LockstepRunner::run(task(inner)):
//   master.cycle_input(t_k)    the TPDOs of the SYNC of period k-1: the plant state at t_k
//   inner.tick(t_k)            the controller reads/writes the master (hal::Arm)
//   master.cycle_output(t_k)   RPDO1 of every axis, then SYNC
//   drives.poll(t_k)           the drives latch the RPDOs at the SYNC; PlantJoints applies the demand and
//                              advances the runner's world (plant, camera exposures, clock) to t_{k+1};
//                              the drives answer with TPDOs (received at t_{k+1})
// So a command acts over (t_k, t_{k+1}] and a measurement is the state at the tick, as with SimArm: no
// extra cycle of delay. The runner's own advance to t_{k+1} afterwards finds the world there already.
// Boot: start() sends NMT reset at the runner's time; the task's enable() waits for the start-up (SDO
// configuration, NMT start) and the CiA 402 power sequence; until all seven drives are operation enabled
// the plant stays braked (PlantJoints) and the runner advances it.
//
// The SimArm of the runner is left disabled; the runner still samples it every tick, which keeps the
// random stream (and so the camera noise) identical to a direct run with the same seed.
#include <array>
#include <cstdint>
#include <memory>

#include "retro/hal/linux/canopen_master.hpp"
#include "retro/sim/drives/can_lockstep_link.hpp"
#include "retro/sim/drives/plant_joints.hpp"
#include "retro/sim/drives/sim_drive.hpp"
#include "retro/sim/lockstep_runner.hpp"

namespace retro::sim {

struct CanLockstepConfig {
  hal::CanopenMasterConfig master{};
  std::array<SimDriveConfig, hal::kArmJoints> drives{};
  double nominal_bitrate = 1e6;  // bit/s, for the bus-load figure (classic CAN; FD arbitration phase)
  double data_bitrate = 5e6;     // bit/s, FD data phase with BRS
  // PlantJoints::brake_release_syncs: 1 = the plant's brakes open one SYNC after every drive reached
  // operation enabled, so the first target it acts on is the controller's (see plant_joints.hpp); 0 = the
  // master's hold target acts for that first period.
  int brake_release_syncs = 1;
};

// Drive units of a Panda-like arm: 19-bit motor encoders (524288 increments per motor revolution), gear
// 100 (joints 1-4) / 50 (joints 5-7), rated torque 0.87 / 0.24 N m, i.e. 1.20e-7 / 2.40e-7 rad per
// increment and 0.087 / 0.012 N m per mille at the joint. Master limits (a safety net above the
// controller's own): position = the plant's joint range, rate 1.1 x qd_max (no acceleration or jerk
// shaping: the controller's interpolation already bounds them, and reshaping would change its motion);
// torque = +-tau_max of the plant, no rate shaping (the limiter's ramp from 0 N m at enable would let the
// arm sag under gravity). `mode` becomes the master's initial RPDO mapping (no re-map on enable).
[[nodiscard]] CanLockstepConfig panda_can_config(const Plant& plant, hal::ControlMode mode,
                                                 hal::Nanoseconds period);

struct CanLockstepStats {
  std::uint64_t cycles = 0;           // master cycles (ticks) run
  std::uint64_t frames = 0;           // frames on the bus (both directions)
  std::uint64_t payload_bytes = 0;
  std::uint64_t dropped = 0;          // frames lost between the ends (CanLockstepLink::dropped)
  std::uint64_t timeouts = 0;         // receives that gave up waiting for the other end (CanLockstepLink::timeouts)
  double wire_s = 0.0;                // seconds on the wire (no stuffing) at the configured bit rates
  double wire_worst_s = 0.0;          // with worst-case bit stuffing
  hal::Nanoseconds enabled_at = -1;   // first tick the master reported the arm enabled (-1: never)
  std::uint64_t enabled_cycles = 0;   // ticks with the arm enabled
  std::uint64_t enabled_frames = 0;   // frames during those ticks
  double enabled_wire_s = 0.0, enabled_wire_worst_s = 0.0;
  bool all_operation_enabled = false; // every drive reported operation enabled at some tick (TPDO statusword)
  // Bus load while enabled (the steady cyclic traffic), fraction of the period: wire time / time.
  [[nodiscard]] double bus_load(hal::Nanoseconds period, bool worst_case) const noexcept {
    if (enabled_cycles == 0 || period <= 0) return 0.0;
    return (worst_case ? enabled_wire_worst_s : enabled_wire_s) /
           (static_cast<double>(enabled_cycles) * hal::to_seconds(period));
  }
};

class CanLockstepArm {
 public:
  // `runner` must outlive this object; its plant backs the drives. The bus is an in-memory one of its own.
  CanLockstepArm(LockstepRunner& runner, const CanLockstepConfig& config);
  // The same over the caller's link (open, and outliving this object), e.g. SocketCanLockstepLink.
  CanLockstepArm(LockstepRunner& runner, const CanLockstepConfig& config, CanLockstepLink& link);
  CanLockstepArm(const CanLockstepArm&) = delete;
  CanLockstepArm& operator=(const CanLockstepArm&) = delete;
  ~CanLockstepArm();

  // After runner.reset(): NMT reset communication and the drives' power-on at the runner's current time.
  // invalid_argument on a bad master configuration.
  hal::Status start();

  [[nodiscard]] hal::Arm& arm() noexcept;
  [[nodiscard]] hal::CanopenMaster& master() noexcept;
  [[nodiscard]] SimDriveSet& drives() noexcept;
  [[nodiscard]] PlantJoints& joints() noexcept;
  // The in-memory bus (inject frames, take it down), or nullptr when the arm runs over the caller's link.
  [[nodiscard]] MemoryCanBus* memory_bus() noexcept;
  [[nodiscard]] CanLockstepLink& link() noexcept;
  // The task for runner.run(): one CAN cycle around inner.tick() per period (see the top of this file).
  // The returned task lives as long as this object; one inner task per CanLockstepArm.
  [[nodiscard]] hal::PeriodicTask& task(hal::PeriodicTask& inner);
  [[nodiscard]] const CanLockstepStats& stats() const noexcept;

  struct Parts;

 private:
  CanLockstepArm(LockstepRunner& runner, const CanLockstepConfig& config, CanLockstepLink* link);
  std::unique_ptr<Parts> p_;
};

}  // namespace retro::sim
