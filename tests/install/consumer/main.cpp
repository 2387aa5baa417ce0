#include <cstdio>

#include <retro/core/finite.hpp>
#include <retro/core/fixed_types.hpp>
#include <retro/hal/arm.hpp>

int main() {
  retro::Vec<double, 7> q = retro::Vec<double, 7>::Zero();
  retro::hal::JointState state;
  state.q = q;
  if (!retro::all_finite(state.q)) return 1;
  std::printf("consumer ok (%s)\n", retro::hal::to_string(retro::hal::ControlMode::torque));
  return 0;
}
