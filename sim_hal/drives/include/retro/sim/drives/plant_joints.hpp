#pragma once
// The CVODE arm plant (retro::sim::Plant) behind the simulated CiA 402 drives: the drives' demands
// become the plant's drive mode and held command for each SYNC interval, so the CAN stack runs
// hardware-in-the-loop style against the same physics as the direct (lockstep) simulation.
//
// Mode mapping: all axes operation enabled in one mode -> that plant mode (position/velocity/torque);
// any axis in quick stop -> Plant quick_stop; otherwise braked. Measurements: q, qd and the actuator
// torque tau_act (the total joint torque, the HAL convention).
#include "retro/sim/drives/sim_drive.hpp"
#include "retro/sim/plant.hpp"

namespace retro::sim {

class PlantJoints final : public JointPlant {
 public:
  explicit PlantJoints(Plant& plant) noexcept : plant_(plant) {}
  void step(const std::array<JointDemand, hal::kArmJoints>& demand, double dt_s,
            std::array<JointMeasurement, hal::kArmJoints>& out) noexcept override;
  [[nodiscard]] bool healthy() const noexcept override { return status_ == PlantStatus::ok; }
  [[nodiscard]] PlantStatus status() const noexcept { return status_; }
  [[nodiscard]] DriveMode mode() const noexcept { return mode_; }

 private:
  Plant& plant_;
  PlantStatus status_ = PlantStatus::ok;
  DriveMode mode_ = DriveMode::braked;
};

}  // namespace retro::sim
