// CVODE plant behind the simulated drives. See plant_joints.hpp.
#include "retro/sim/drives/plant_joints.hpp"

namespace retro::sim {

void PlantJoints::step(const std::array<JointDemand, hal::kArmJoints>& demand, double dt_s,
                       std::array<JointMeasurement, hal::kArmJoints>& out) noexcept {
  namespace ds = hal::cia402;
  bool all_powered = true, any_quick = false, same_mode = true;
  for (const JointDemand& d : demand) {
    all_powered = all_powered && d.powered && !d.quick_stop;
    any_quick = any_quick || d.quick_stop;
    same_mode = same_mode && d.mode == demand[0].mode;
  }
  DriveMode m = DriveMode::braked;
  if (any_quick) {
    m = DriveMode::quick_stop;
  } else if (all_powered && same_mode) {
    switch (demand[0].mode) {
      case ds::OperationMode::cyclic_sync_position: m = DriveMode::position; break;
      case ds::OperationMode::cyclic_sync_velocity: m = DriveMode::velocity; break;
      case ds::OperationMode::cyclic_sync_torque: m = DriveMode::torque; break;
      default: m = DriveMode::braked; break;
    }
  }
  if (m == DriveMode::braked || m == DriveMode::quick_stop) {
    release_wait_ = 0;
  } else if (mode_ == DriveMode::braked && release_wait_ < brake_release_syncs) {
    ++release_wait_;  // the brakes are still opening: the drives do not act on this interval's target
    m = DriveMode::braked;
  }
  if (status_ == PlantStatus::ok) {
    if (m != mode_ || m != plant_.drive_mode()) {
      const PlantStatus s = plant_.set_drive_mode(m);
      if (s != PlantStatus::ok) status_ = s;
      mode_ = m;
    }
    if (m == DriveMode::position || m == DriveMode::velocity || m == DriveMode::torque) {
      JointVector v;
      for (int i = 0; i < hal::kArmJoints; ++i) v[i] = demand[static_cast<std::size_t>(i)].target;
      const PlantStatus s = plant_.set_command(v);
      if (s != PlantStatus::ok) status_ = s;
    }
    if (status_ == PlantStatus::ok) {
      const PlantStatus s =
          advance_ != nullptr ? advance_(advance_context_, dt_s) : plant_.advance_to(plant_.time_s() + dt_s);
      if (s != PlantStatus::ok) status_ = s;
    }
  }
  const PlantState& st = plant_.state();
  for (int i = 0; i < hal::kArmJoints; ++i) {
    JointMeasurement& o = out[static_cast<std::size_t>(i)];
    o.q = st.q[i];
    o.qd = st.qd[i];
    o.tau = st.tau_act[i];
  }
}

}  // namespace retro::sim
