// Links retro::sim_hal (and retro::sim_drives: a simulated drive boots): the CVODE plant holds the arm against gravity for 0.2 s
// (SUNDIALS through the exported link interface), and a randomized throw comes from the seeded generator.
#include <cmath>
#include <cstdio>

#include <retro/sim/ball_throw.hpp>
#include <retro/sim/drives/sim_drive.hpp>
#include <retro/sim/plant.hpp>
#include <retro/sim/sim_random.hpp>

int main() {
  retro::sim::Plant plant;
  if (!plant.config_error().empty()) {
    std::printf("sim_hal: %s\n", plant.config_error().c_str());
    return 1;
  }
  retro::sim::JointVector q = retro::sim::JointVector::Zero();
  q(3) = -1.5;
  q(5) = 1.5;
  const retro::sim::JointVector g = plant.gravity_torque(q);
  if (plant.reset(q, retro::sim::JointVector::Zero(), g) != retro::sim::PlantStatus::ok ||
      plant.set_drive_mode(retro::sim::DriveMode::torque) != retro::sim::PlantStatus::ok ||
      plant.set_command(g) != retro::sim::PlantStatus::ok ||
      plant.advance_to(0.2) != retro::sim::PlantStatus::ok) {
    std::printf("sim_hal: the plant failed: %s\n", plant.message().c_str());
    return 1;
  }
  const double moved = (plant.state().q - q).norm();
  if (!std::isfinite(moved) || moved > 0.05) {
    std::printf("sim_hal: gravity compensation moved the arm by %g rad\n", moved);
    return 1;
  }
  retro::sim::SimRandom rng(7);
  const retro::sim::BallThrow t = retro::sim::sample_throw(retro::sim::ThrowDistribution{}, retro::sim::BallConfig{}, rng);
  // a simulated CiA 402 drive (retro::sim_drives) boots and sends its boot-up heartbeat
  retro::sim::SimDrive drive;
  retro::hal::CanFrame frames[8];
  std::size_t sent = 0;
  drive.boot(0, frames, 8, sent);
  if (sent == 0) {
    std::printf("sim_drives: no boot-up frame\n");
    return 1;
  }
  std::printf("consumer sim_hal ok (moved %.2e rad in 0.2 s, throw released at %.3f s, drive sent %zu frames)\n", moved,
              t.release_time_s, sent);
  return 0;
}
