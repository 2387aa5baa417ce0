#pragma once
// The CVODE arm plant (retro::sim::Plant) behind the simulated CiA 402 drives: the drives' demands
// become the plant's drive mode and held command for each SYNC interval, so the CAN stack runs
// hardware-in-the-loop style against the same physics as the direct (lockstep) simulation.
//
// Mode mapping: all axes operation enabled in one mode -> that plant mode (position/velocity/torque);
// any axis in quick stop -> Plant quick_stop; otherwise braked. Measurements: q, qd and the actuator
// torque tau_act (the total joint torque, the HAL convention).
//
// Brake release: with brake_release_syncs = n > 0 the plant stays braked for the first n SYNC intervals
// after every drive reached operation enabled (a brake release time of n periods, during which the drive
// does not act on its target). n = 1 makes the first target the plant acts on the one the master sent
// after it saw operation enabled, i.e. the controller's first command, not the master's hold target (the
// measured position in CSP, 0 N m in CST: the arm would fall freely for one period).
//
// Time: by default each SYNC advances the plant by the SYNC interval itself. Under the lockstep runner the
// world (plant, camera exposures, clock) must advance together: set_advance() installs the function that
// does it (CanLockstepArm: LockstepRunner::advance_world_to the next period), called once per SYNC after
// the demand is applied, so the TPDOs that follow report the state at the end of the interval.
#include "retro/sim/drives/sim_drive.hpp"
#include "retro/sim/plant.hpp"

namespace retro::sim {

class PlantJoints final : public JointPlant {
 public:
  // Advances the world by one SYNC interval dt_s (the plant among it); returns the plant's status.
  using AdvanceFn = PlantStatus (*)(void* context, double dt_s) noexcept;

  explicit PlantJoints(Plant& plant) noexcept : plant_(plant) {}
  void set_advance(AdvanceFn fn, void* context) noexcept {
    advance_ = fn;
    advance_context_ = context;
  }
  void step(const std::array<JointDemand, hal::kArmJoints>& demand, double dt_s,
            std::array<JointMeasurement, hal::kArmJoints>& out) noexcept override;
  [[nodiscard]] bool healthy() const noexcept override { return status_ == PlantStatus::ok; }
  [[nodiscard]] PlantStatus status() const noexcept { return status_; }
  [[nodiscard]] DriveMode mode() const noexcept { return mode_; }
  int brake_release_syncs = 0;

 private:
  Plant& plant_;
  AdvanceFn advance_ = nullptr;
  void* advance_context_ = nullptr;
  PlantStatus status_ = PlantStatus::ok;
  DriveMode mode_ = DriveMode::braked;
  int release_wait_ = 0;  // SYNC intervals the brakes have been kept closed with every drive enabled
};

}  // namespace retro::sim
