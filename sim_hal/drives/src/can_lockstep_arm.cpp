// Hardware in the loop under the lockstep runner. See can_lockstep_arm.hpp.
#include "retro/sim/drives/can_lockstep_arm.hpp"

#include <optional>

#include "retro/model/panda.hpp"

namespace retro::sim {

CanLockstepConfig panda_can_config(const Plant& plant, hal::ControlMode mode, hal::Nanoseconds period) {
  namespace pd = model::panda;
  CanLockstepConfig c{};
  c.master.period = period;
  c.master.initial_mode = mode;
  const JointVector qmin = plant.joint_min(), qmax = plant.joint_max(), tau = plant.torque_max();
  for (int i = 0; i < hal::kArmJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    hal::AxisConfig& a = c.master.axes[k];
    a.node = static_cast<std::uint8_t>(i + 1);
    a.units.increments_per_motor_rev = 524288.0;
    a.units.gear_ratio = i < 4 ? 100.0 : 50.0;
    a.units.rated_torque_Nm = i < 4 ? 0.87 : 0.24;
    // The master's limiter is on in every mode, 10 % above the controller's own limits: the controller
    // keeps its commands inside those, so the limiter shapes only what the controller would never send.
    a.position = {qmin[i], qmax[i], 1.1 * pd::kQdMax[i], 1.1 * pd::kQddMax[i], 1.1 * pd::kJerkMax[i]};
    a.velocity = {-pd::kQdMax[i], pd::kQdMax[i], pd::kQddMax[i], pd::kJerkMax[i], 0.0};
    a.torque = {-tau[i], tau[i], 1.1 * pd::kDtauMax, 0.0, 0.0};
    c.drives[k].node = a.node;
    c.drives[k].units = a.units;
  }
  return c;
}

namespace {

class CycleTask final : public hal::PeriodicTask {
 public:
  CycleTask(CanLockstepArm::Parts& p, hal::PeriodicTask& inner) noexcept;
  hal::TickOutcome tick(hal::Nanoseconds now) noexcept override;
  void on_abort() noexcept override { cycle_.on_abort(); }

 private:
  CanLockstepArm::Parts& p_;
  hal::CanopenCycleTask cycle_;
};

}  // namespace

struct CanLockstepArm::Parts {
  Parts(LockstepRunner& r, const CanLockstepConfig& c, CanLockstepLink* external)
      : runner(r),
        config(c),
        own(external == nullptr ? std::make_unique<MemoryLockstepLink>() : nullptr),
        link(external == nullptr ? *own : *external),
        joints(r.plant()),
        master(link.master_end(), c.master),
        drives(link.drive_end(), c.drives, &joints) {}
  LockstepRunner& runner;
  CanLockstepConfig config;
  std::unique_ptr<MemoryLockstepLink> own;  // the default in-memory bus, when no link was given
  CanLockstepLink& link;
  PlantJoints joints;
  hal::CanopenMaster master;
  SimDriveSet drives;
  CanLockstepStats stats{};
  std::optional<CycleTask> task;

  // PlantJoints' clock: one SYNC interval = one control period of the runner's world.
  static PlantStatus advance(void* context, double /*dt_s: the drives' estimate; the period is exact*/) noexcept {
    auto* p = static_cast<Parts*>(context);
    const hal::Nanoseconds next = p->runner.lockstep_clock().now() + p->config.master.period;
    return p->runner.advance_world_to(next) == hal::Status::ok ? PlantStatus::ok : PlantStatus::failed;
  }
};

CycleTask::CycleTask(CanLockstepArm::Parts& p, hal::PeriodicTask& inner) noexcept : p_(p), cycle_(p.master, inner) {}

hal::TickOutcome CycleTask::tick(hal::Nanoseconds now) noexcept {
  CanLockstepStats& s = p_.stats;
  const CanLockstepConfig& c = p_.config;
  const hal::WireTally& wire = p_.link.tally();
  const std::uint64_t frames0 = wire.frames;
  const double wire0 = wire.seconds(c.nominal_bitrate, c.data_bitrate, false);
  const double worst0 = wire.seconds(c.nominal_bitrate, c.data_bitrate, true);
  const hal::TickOutcome o = cycle_.tick(now);  // cycle_input, the controller, cycle_output (RPDOs, SYNC)
  const bool enabled = p_.master.state() == hal::ArmState::enabled;
  p_.drives.poll(now);  // the SYNC: demand -> plant, world to t + period, TPDOs
  ++s.cycles;
  bool all = true;
  for (int i = 0; i < hal::kArmJoints; ++i)
    all = all && p_.master.axis(i).power == hal::cia402::PowerState::operation_enabled;
  s.all_operation_enabled = s.all_operation_enabled || all;
  if (enabled) {
    if (s.enabled_at < 0) s.enabled_at = now;
    ++s.enabled_cycles;
    s.enabled_frames += wire.frames - frames0;
    s.enabled_wire_s += wire.seconds(c.nominal_bitrate, c.data_bitrate, false) - wire0;
    s.enabled_wire_worst_s += wire.seconds(c.nominal_bitrate, c.data_bitrate, true) - worst0;
  }
  s.frames = wire.frames;
  s.payload_bytes = wire.payload_bytes;
  s.dropped = p_.link.dropped();
  s.timeouts = p_.link.timeouts();
  s.wire_s = wire.seconds(c.nominal_bitrate, c.data_bitrate, false);
  s.wire_worst_s = wire.seconds(c.nominal_bitrate, c.data_bitrate, true);
  return o;
}

CanLockstepArm::CanLockstepArm(LockstepRunner& runner, const CanLockstepConfig& config)
    : CanLockstepArm(runner, config, nullptr) {}

CanLockstepArm::CanLockstepArm(LockstepRunner& runner, const CanLockstepConfig& config, CanLockstepLink& link)
    : CanLockstepArm(runner, config, &link) {}

CanLockstepArm::CanLockstepArm(LockstepRunner& runner, const CanLockstepConfig& config, CanLockstepLink* link)
    : p_(std::make_unique<Parts>(runner, config, link)) {
  p_->joints.set_advance(&Parts::advance, p_.get());
  p_->joints.brake_release_syncs = config.brake_release_syncs;
}

CanLockstepArm::~CanLockstepArm() = default;

hal::Status CanLockstepArm::start() {
  const hal::Nanoseconds now = p_->runner.lockstep_clock().now();
  const hal::Status s = p_->master.start(now);
  if (s != hal::Status::ok) return s;
  p_->drives.boot(now);
  return hal::Status::ok;
}

hal::Arm& CanLockstepArm::arm() noexcept { return p_->master; }
hal::CanopenMaster& CanLockstepArm::master() noexcept { return p_->master; }
SimDriveSet& CanLockstepArm::drives() noexcept { return p_->drives; }
PlantJoints& CanLockstepArm::joints() noexcept { return p_->joints; }
MemoryCanBus* CanLockstepArm::memory_bus() noexcept { return p_->own ? &p_->own->bus() : nullptr; }
CanLockstepLink& CanLockstepArm::link() noexcept { return p_->link; }
const CanLockstepStats& CanLockstepArm::stats() const noexcept { return p_->stats; }

hal::PeriodicTask& CanLockstepArm::task(hal::PeriodicTask& inner) {
  p_->task.emplace(*p_, inner);
  return *p_->task;
}

}  // namespace retro::sim
