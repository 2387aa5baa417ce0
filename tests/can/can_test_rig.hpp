#pragma once
// A master and seven simulated drives on one transport pair, stepped in lockstep (test helper).
#include <array>
#include <cmath>

#include "retro/hal/linux/canopen_master.hpp"
#include "retro/sim/drives/sim_drive.hpp"

namespace retro::test {

inline hal::AxisConfig test_axis(int i) {
  hal::AxisConfig a{};
  a.node = static_cast<std::uint8_t>(i + 1);
  a.units.increments_per_motor_rev = 524288.0;
  a.units.gear_ratio = i < 4 ? 100.0 : 50.0;
  a.units.rated_torque_Nm = i < 4 ? 0.87 : 0.24;
  a.position = {-2.8, 2.8, 2.5, 15.0, 5000.0};
  a.velocity = {-2.5, 2.5, 15.0, 5000.0, 0.0};
  a.torque = {i < 4 ? -87.0 : -12.0, i < 4 ? 87.0 : 12.0, 1000.0, 0.0, 0.0};
  return a;
}

inline hal::CanopenMasterConfig test_master_config(bool fd = false) {
  hal::CanopenMasterConfig c{};
  for (int i = 0; i < hal::kArmJoints; ++i) c.axes[static_cast<std::size_t>(i)] = test_axis(i);
  c.fd = fd;
  return c;
}

inline std::array<sim::SimDriveConfig, hal::kArmJoints> test_drive_configs() {
  std::array<sim::SimDriveConfig, hal::kArmJoints> d{};
  for (int i = 0; i < hal::kArmJoints; ++i) {
    d[static_cast<std::size_t>(i)].node = static_cast<std::uint8_t>(i + 1);
    d[static_cast<std::size_t>(i)].units = test_axis(i).units;
  }
  return d;
}

}  // namespace retro::test
