// CANopen master for seven CiA 402 drives. See canopen_master.hpp for the protocol and the safe state.
#include "retro/hal/linux/canopen_master.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace retro::hal {

namespace co = canopen;
namespace ds = cia402;

namespace {
constexpr std::uint32_t target_word(ControlMode m) noexcept {
  switch (m) {
    case ControlMode::position: return 0x607A0020u;
    case ControlMode::velocity: return 0x60FF0020u;
    case ControlMode::torque: return 0x60710010u;
  }
  return 0x607A0020u;
}
constexpr ds::OperationMode op_mode(ControlMode m) noexcept {
  switch (m) {
    case ControlMode::position: return ds::OperationMode::cyclic_sync_position;
    case ControlMode::velocity: return ds::OperationMode::cyclic_sync_velocity;
    case ControlMode::torque: return ds::OperationMode::cyclic_sync_torque;
  }
  return ds::OperationMode::cyclic_sync_position;
}
bool limits_valid(const LimiterSettings& l) noexcept {
  return std::isfinite(l.value_min) && std::isfinite(l.value_max) && l.value_min < l.value_max &&
         std::isfinite(l.rate_max) && l.rate_max >= 0 && std::isfinite(l.accel_max) && l.accel_max >= 0 &&
         std::isfinite(l.jerk_max) && l.jerk_max >= 0;
}
}  // namespace

CanopenMaster::CanopenMaster(CanTransport& bus, const CanopenMasterConfig& config) noexcept
    : bus_(bus), config_(config) {}

int CanopenMaster::axis_of_node(std::uint8_t node) const noexcept {
  for (int i = 0; i < kArmJoints; ++i)
    if (config_.axes[static_cast<std::size_t>(i)].node == node) return i;
  return -1;
}

bool CanopenMaster::all_axes(ds::PowerState s) const noexcept {
  for (const AxisStatus& a : axes_)
    if (a.power != s) return false;
  return true;
}

const LimiterSettings& CanopenMaster::limits(int axis) const noexcept {
  const AxisConfig& a = config_.axes[static_cast<std::size_t>(axis)];
  switch (mode_) {
    case ControlMode::position: return a.position;
    case ControlMode::velocity: return a.velocity;
    case ControlMode::torque: return a.torque;
  }
  return a.position;
}

Status CanopenMaster::start(Nanoseconds now) noexcept {
  if (config_.period <= 0 || config_.heartbeat_timeout <= 0 || config_.sdo_timeout <= 0 ||
      config_.quick_stop_cycles < 0 || config_.stale_limit_cycles < 1 || config_.missed_sync_limit < 1 ||
      config_.receive_budget == 0 || config_.heartbeat_producer_ms == 0)
    return Status::invalid_argument;
  for (int i = 0; i < kArmJoints; ++i) {
    const AxisConfig& a = config_.axes[static_cast<std::size_t>(i)];
    if (!co::valid_node(a.node) || axis_of_node(a.node) != i || !a.units.valid() || !limits_valid(a.position) ||
        !limits_valid(a.velocity) || !limits_valid(a.torque))
      return Status::invalid_argument;
  }
  axes_ = {};
  for (AxisRuntime& r : run_) r = AxisRuntime{};
  counters_ = {};
  trip_ = TripReason::none;
  trip_axis_ = -1;
  safe_disabled_ = false;
  target_ = ds::Target::disabled;
  mode_ = config_.initial_mode;
  build_sdo_plan(config_.initial_mode);
  mapped_mode_ = config_.initial_mode;
  after_config_ = MasterPhase::starting;
  CanFrame f{};
  (void)co::encode_nmt(co::NmtCommand::reset_communication, 0, f);
  queue(f);
  flush();
  phase_ = MasterPhase::booting;
  phase_start_ = now;
  last_output_ = 0;
  return Status::ok;
}

void CanopenMaster::build_sdo_plan(ControlMode mode) noexcept {
  const bool remap_only = phase_ == MasterPhase::operational;
  plan_size_ = 0;
  auto add = [this](std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t value, bool add_node) {
    if (plan_size_ < kMaxSdoSteps) plan_[plan_size_++] = SdoStep{index, sub, size, value, add_node};
  };
  namespace o = ds::object301;
  if (!remap_only) {
    add(o::device_name, 0, 0, 0, false);
    add(o::heartbeat_producer, 0, 2, config_.heartbeat_producer_ms, false);
  }
  add(o::rpdo_comm, 1, 4, o::cob_id_invalid | co::kCobRpdo[0], true);
  add(o::rpdo_map, 0, 1, 0, false);
  add(o::rpdo_map, 1, 4, 0x60400010u, false);
  add(o::rpdo_map, 2, 4, 0x60600008u, false);
  add(o::rpdo_map, 3, 4, target_word(mode), false);
  add(o::rpdo_map, 0, 1, 3, false);
  add(o::rpdo_comm, 2, 1, 1, false);
  add(o::rpdo_comm, 1, 4, co::kCobRpdo[0], true);
  rpdo_map_ = {};
  rpdo_map_.entries[0] = co::from_mapping_word(0x60400010u);
  rpdo_map_.entries[1] = co::from_mapping_word(0x60600008u);
  rpdo_map_.entries[2] = co::from_mapping_word(target_word(mode));
  rpdo_map_.count = 3;
  if (!remap_only) {
    tpdo1_map_ = {};
    tpdo2_map_ = {};
    tpdo1_map_.entries[0] = co::from_mapping_word(0x60410010u);
    tpdo1_map_.entries[1] = co::from_mapping_word(0x60610008u);
    tpdo1_map_.entries[2] = co::from_mapping_word(0x60640020u);
    tpdo1_map_.count = 3;
    if (config_.fd) {
      tpdo1_map_.entries[3] = co::from_mapping_word(0x606C0020u);
      tpdo1_map_.entries[4] = co::from_mapping_word(0x60770010u);
      tpdo1_map_.count = 5;
    } else {
      tpdo2_map_.entries[0] = co::from_mapping_word(0x606C0020u);
      tpdo2_map_.entries[1] = co::from_mapping_word(0x60770010u);
      tpdo2_map_.count = 2;
    }
    add(o::tpdo_comm, 1, 4, o::cob_id_invalid | co::kCobTpdo[0], true);
    add(o::tpdo_map, 0, 1, 0, false);
    for (std::uint8_t k = 0; k < tpdo1_map_.count; ++k)
      add(o::tpdo_map, static_cast<std::uint8_t>(k + 1), 4, co::mapping_word(tpdo1_map_.entries[k]), false);
    add(o::tpdo_map, 0, 1, tpdo1_map_.count, false);
    add(o::tpdo_comm, 2, 1, 1, false);
    add(o::tpdo_comm, 1, 4, co::kCobTpdo[0], true);
    add(o::tpdo_comm + 1, 1, 4, o::cob_id_invalid | co::kCobTpdo[1], true);
    if (!config_.fd) {
      add(o::tpdo_map + 1, 0, 1, 0, false);
      for (std::uint8_t k = 0; k < tpdo2_map_.count; ++k)
        add(o::tpdo_map + 1, static_cast<std::uint8_t>(k + 1), 4, co::mapping_word(tpdo2_map_.entries[k]), false);
      add(o::tpdo_map + 1, 0, 1, tpdo2_map_.count, false);
      add(o::tpdo_comm + 1, 2, 1, 1, false);
      add(o::tpdo_comm + 1, 1, 4, co::kCobTpdo[1], true);
    }
  }
  add(ds::object::modes_of_operation, 0, 1, static_cast<std::uint8_t>(op_mode(mode)), false);
  for (AxisRuntime& r : run_) {
    r.sdo.reset();
    r.step = 0;
  }
}

void CanopenMaster::queue(const CanFrame& f) noexcept {
  if (tx_count_ < tx_.size()) {
    tx_[tx_count_++] = f;
  } else {
    ++counters_.send_failures;
  }
}

void CanopenMaster::flush() noexcept {
  if (tx_count_ == 0) return;
  std::size_t sent = 0;
  const CanStatus s = bus_.send(tx_.data(), tx_count_, sent);
  counters_.frames_sent += sent;
  if (s != CanStatus::ok || sent != tx_count_) {
    counters_.send_failures += tx_count_ - sent;
    ++send_fail_cycles_;
    if (s == CanStatus::interface_down) trip(TripReason::bus_off, -1);
    if (send_fail_cycles_ > config_.missed_sync_limit) trip(TripReason::send_failed, -1);
  } else {
    send_fail_cycles_ = 0;
  }
  tx_count_ = 0;
}

void CanopenMaster::trip(TripReason r, int axis) noexcept {
  if (phase_ == MasterPhase::idle || trip_ != TripReason::none) return;
  trip_ = r;
  trip_axis_ = axis;
  cycles_since_trip_ = 0;
  safe_disabled_ = false;
  allow_fault_reset_ = false;
  enable_pending_ = false;
  target_ = ds::Target::quick_stop;
  ++counters_.trips;
}

void CanopenMaster::handle_frame(const CanFrame& f, Nanoseconds now) noexcept {
  ++counters_.frames_received;
  const co::FrameClass c = co::classify(f);
  const int axis = c.node != 0 ? axis_of_node(c.node) : -1;
  const bool running = phase_ == MasterPhase::operational;
  switch (c.kind) {
    case co::FrameKind::error: {
      ++counters_.error_frames;
      CanErrorInfo e{};
      (void)decode_error_frame(f, e);
      bus_error_ = e;
      if (e.bus_off) trip(TripReason::bus_off, -1);
      else if (e.error_passive) trip(TripReason::error_passive, -1);
      else if (e.controller_overflow) trip(TripReason::controller_overflow, -1);
      return;
    }
    case co::FrameKind::heartbeat: {
      if (axis < 0) break;
      std::uint8_t node = 0;
      co::NmtState st{};
      if (co::decode_heartbeat(f, node, st) != co::CodecStatus::ok) {
        ++counters_.malformed_frames;
        if (running) trip(TripReason::wrong_length, axis);
        return;
      }
      AxisStatus& a = axes_[static_cast<std::size_t>(axis)];
      a.nmt = st;
      a.last_heartbeat = now;
      if (st == co::NmtState::boot_up) {
        a.booted = true;
        if (running || phase_ == MasterPhase::starting) trip(TripReason::unexpected_boot, axis);
      }
      return;
    }
    case co::FrameKind::emcy: {
      if (axis < 0) break;
      std::uint8_t node = 0;
      co::Emcy e{};
      ++counters_.emcy_frames;
      if (co::decode_emcy(f, node, e) != co::CodecStatus::ok) {
        ++counters_.malformed_frames;
        trip(TripReason::wrong_length, axis);
        return;
      }
      axes_[static_cast<std::size_t>(axis)].emcy_code = e.code;
      if (e.code != 0) trip(TripReason::emcy, axis);
      return;
    }
    case co::FrameKind::tpdo: {
      if (axis < 0 || c.pdo_number > 2) break;
      AxisStatus& a = axes_[static_cast<std::size_t>(axis)];
      AxisRuntime& r = run_[static_cast<std::size_t>(axis)];
      const co::PdoMapping& m = c.pdo_number == 1 ? tpdo1_map_ : tpdo2_map_;
      if (m.count == 0) {
        ++counters_.unexpected_frames;
        return;
      }
      std::uint64_t raw[co::kPdoMaxEntries] = {};
      if (co::unpack_pdo(m, f, raw) != co::CodecStatus::ok) {
        ++counters_.malformed_frames;
        if (running) trip(TripReason::wrong_length, axis);
        return;
      }
      for (std::size_t k = 0; k < m.count; ++k) {
        switch (m.entries[k].index) {
          case ds::object::statusword:
            a.statusword = static_cast<std::uint16_t>(raw[k]);
            a.power = ds::decode_statusword(a.statusword);
            break;
          case ds::object::modes_display: a.mode_display = static_cast<std::int8_t>(co::sign_extend(raw[k], 8)); break;
          case ds::object::position_actual: a.position_inc = static_cast<std::int32_t>(co::sign_extend(raw[k], 32)); break;
          case ds::object::velocity_actual: a.velocity_inc_s = static_cast<std::int32_t>(co::sign_extend(raw[k], 32)); break;
          case ds::object::torque_actual: a.torque_per_mille = static_cast<std::int16_t>(co::sign_extend(raw[k], 16)); break;
          default: break;
        }
      }
      a.last_tpdo = now;
      a.seen_tpdo = true;
      if (c.pdo_number == 1) r.got_tpdo1 = true;
      else r.got_tpdo2 = true;
      return;
    }
    case co::FrameKind::sdo_tx: {
      if (axis < 0) break;
      CanFrame out{};
      AxisRuntime& r = run_[static_cast<std::size_t>(axis)];
      if (r.sdo.result() != co::SdoResult::in_progress) {
        ++counters_.unexpected_frames;
        return;
      }
      if (r.sdo.on_frame(f, now, out)) queue(out);
      return;
    }
    case co::FrameKind::nmt:
    case co::FrameKind::sync:
    case co::FrameKind::rpdo:
    case co::FrameKind::sdo_rx:
      // This master never receives its own frames: these come from a second master (or a tool acting
      // as one), which can command the drives behind this one's back.
      ++counters_.unexpected_frames;
      trip(TripReason::foreign_master, axis);
      return;
    case co::FrameKind::unknown: break;
  }
  ++counters_.unknown_frames;
}

void CanopenMaster::run_startup(Nanoseconds now) noexcept {
  switch (phase_) {
    case MasterPhase::booting: {
      bool all = true;
      for (const AxisStatus& a : axes_) all = all && a.booted;
      if (all) {
        phase_ = MasterPhase::configuring;
        phase_start_ = now;
      } else if (now - phase_start_ > config_.boot_timeout) {
        phase_ = MasterPhase::failed;
        trip(TripReason::startup_failed, -1);
      }
      return;
    }
    case MasterPhase::configuring: {
      bool all_done = true;
      for (int i = 0; i < kArmJoints; ++i) {
        AxisRuntime& r = run_[static_cast<std::size_t>(i)];
        AxisStatus& a = axes_[static_cast<std::size_t>(i)];
        const std::uint8_t node = config_.axes[static_cast<std::size_t>(i)].node;
        CanFrame out{};
        if (r.sdo.poll(now, out)) queue(out);
        const co::SdoResult res = r.sdo.result();
        if (res == co::SdoResult::in_progress) {
          all_done = false;
          continue;
        }
        if (res == co::SdoResult::timed_out ||
            (res == co::SdoResult::aborted && plan_[r.step].index != ds::object301::device_name)) {
          phase_ = MasterPhase::failed;
          trip(TripReason::startup_failed, i);
          return;
        }
        if (res == co::SdoResult::done && plan_[r.step].size == 0) {
          const std::size_t n = r.sdo.size() < a.device_name.size() - 1 ? r.sdo.size() : a.device_name.size() - 1;
          std::memcpy(a.device_name.data(), r.sdo.data(), n);
          a.device_name[n] = '\0';
        }
        if (res != co::SdoResult::idle) ++r.step;
        r.sdo.reset();
        if (r.step >= plan_size_) continue;
        all_done = false;
        const SdoStep& s = plan_[r.step];
        bool ok = false;
        if (s.size == 0) {
          ok = r.sdo.start_upload(node, s.index, s.sub, now, config_.sdo_timeout, out);
        } else {
          const std::uint32_t v = s.value + (s.add_node ? node : 0u);
          std::uint8_t bytes[4];
          co::put_u32(bytes, v);
          ok = r.sdo.start_download(node, s.index, s.sub, bytes, s.size, now, config_.sdo_timeout, out);
        }
        if (ok) queue(out);
      }
      if (all_done) {
        CanFrame f{};
        (void)co::encode_nmt(co::NmtCommand::start, 0, f);
        queue(f);
        phase_ = MasterPhase::starting;
        phase_start_ = now;
      } else if (now - phase_start_ > config_.boot_timeout) {
        phase_ = MasterPhase::failed;
        trip(TripReason::startup_failed, -1);
      }
      return;
    }
    case MasterPhase::starting: {
      bool all = true;
      for (const AxisStatus& a : axes_) all = all && a.nmt == co::NmtState::operational;
      if (all) {
        phase_ = MasterPhase::operational;
        for (AxisStatus& a : axes_) a.last_heartbeat = now;
        for (AxisRuntime& r : run_) r.missing_cycles = 0;
        if (enable_pending_) {
          enable_pending_ = false;
          target_ = ds::Target::operation_enabled;
          reset_limiters();
        }
      } else if (now - phase_start_ > config_.boot_timeout) {
        phase_ = MasterPhase::failed;
        trip(TripReason::startup_failed, -1);
      }
      return;
    }
    default: return;
  }
}

void CanopenMaster::check_safety(Nanoseconds now) noexcept {
  if (phase_ != MasterPhase::operational) return;
  const bool active = target_ != ds::Target::disabled;
  for (int i = 0; i < kArmJoints; ++i) {
    const AxisStatus& a = axes_[static_cast<std::size_t>(i)];
    AxisRuntime& r = run_[static_cast<std::size_t>(i)];
    if (active && (a.power == ds::PowerState::fault || a.power == ds::PowerState::fault_reaction_active))
      trip(TripReason::drive_fault, i);
    if (now - a.last_heartbeat > config_.heartbeat_timeout) trip(TripReason::heartbeat_lost, i);
    if (a.nmt != co::NmtState::operational) trip(TripReason::unexpected_boot, i);
    if (last_output_ != 0) {
      const bool got = r.got_tpdo1 && (config_.fd || r.got_tpdo2);
      r.missing_cycles = got ? 0 : r.missing_cycles + 1;
      if (r.missing_cycles >= config_.stale_limit_cycles) trip(TripReason::stale, i);
    }
    r.got_tpdo1 = r.got_tpdo2 = false;
  }
}

void CanopenMaster::cycle_input(Nanoseconds now) noexcept {
  if (phase_ == MasterPhase::idle) return;
  std::size_t total = 0;
  const std::uint64_t unknown_before = counters_.unknown_frames;
  bool overload = false;
  for (;;) {
    const std::size_t room = config_.receive_budget - total;
    if (room == 0) {
      overload = true;
      break;
    }
    const std::size_t want = room < rx_.size() ? room : rx_.size();
    std::size_t n = 0;
    const CanStatus s = bus_.receive(rx_.data(), want, n);
    for (std::size_t i = 0; i < n; ++i) handle_frame(rx_[i], now);
    total += n;
    if (s != CanStatus::ok) {
      trip(TripReason::bus_off, -1);
      break;
    }
    if (n < want) break;
  }
  if (counters_.unknown_frames - unknown_before > static_cast<std::uint64_t>(config_.unknown_flood_limit))
    trip(TripReason::unknown_flood, -1);
  if (overload) trip(TripReason::receive_overload, -1);
  run_startup(now);
  check_safety(now);
  // Axes not yet driven start their limiter from what read() reports now, so that a controller whose
  // first command equals the measured position passes through unshaped.
  for (int i = 0; i < kArmJoints; ++i) {
    AxisRuntime& r = run_[static_cast<std::size_t>(i)];
    const AxisStatus& a = axes_[static_cast<std::size_t>(i)];
    if (!r.has_command || a.power != ds::PowerState::operation_enabled || target_ != ds::Target::operation_enabled) {
      r.limiter.reset(mode_ == ControlMode::position
                          ? config_.axes[static_cast<std::size_t>(i)].units.position_to_si(a.position_inc)
                          : 0.0);
      r.limiter_started = false;
    }
  }
  last_input_ = now;
}

void CanopenMaster::reset_limiters() noexcept {
  for (int i = 0; i < kArmJoints; ++i) {
    AxisRuntime& r = run_[static_cast<std::size_t>(i)];
    const AxisStatus& a = axes_[static_cast<std::size_t>(i)];
    const AxisUnits& u = config_.axes[static_cast<std::size_t>(i)].units;
    r.limiter.reset(mode_ == ControlMode::position ? u.position_to_si(a.position_inc) : 0.0);
    r.has_command = false;
    r.limiter_started = false;
  }
}

void CanopenMaster::cycle_output(Nanoseconds now) noexcept {
  if (phase_ == MasterPhase::idle) return;
  if (trip_ != TripReason::none) {
    ++cycles_since_trip_;
    if (cycles_since_trip_ > config_.quick_stop_cycles) {
      target_ = ds::Target::disabled;
      safe_disabled_ = true;
    }
  }
  if (phase_ == MasterPhase::operational) {
    if (last_output_ != 0 && now - last_output_ > config_.period + config_.period / 2) {
      ++late_cycles_;
      ++counters_.missed_syncs;
      if (late_cycles_ >= config_.missed_sync_limit) trip(TripReason::missed_sync, -1);
    } else {
      late_cycles_ = 0;
    }
    const double dt_s = to_seconds(config_.period);
    for (int i = 0; i < kArmJoints; ++i) {
      AxisStatus& a = axes_[static_cast<std::size_t>(i)];
      AxisRuntime& r = run_[static_cast<std::size_t>(i)];
      const AxisConfig& ac = config_.axes[static_cast<std::size_t>(i)];
      std::uint16_t cw = ds::next_controlword(a.power, target_, r.reset_phase);
      if (a.power == ds::PowerState::fault && !allow_fault_reset_) cw = ds::cw::disable_voltage;
      a.controlword = cw;
      std::int64_t target = 0;
      const bool drive = a.power == ds::PowerState::operation_enabled && target_ == ds::Target::operation_enabled;
      if (drive && r.has_command) {
        // Position: the limiter starts at the measured position (reset while the axis was held), so the
        // first target is the measured one moved on by at most the limits. Torque: it starts at the first
        // command (within the torque range), the holding torque the controller computed: a ramp from
        // the zero torque of the held axis would let the arm sag under gravity for tens of ms.
        if (mode_ == ControlMode::torque && !r.limiter_started)
          r.limiter.reset(std::clamp(r.command, limits(i).value_min, limits(i).value_max));
        r.limiter_started = true;
        const std::uint64_t before = r.limiter.limited();
        const double v = r.limiter.apply(limits(i), r.command, dt_s);
        counters_.limited_commands += r.limiter.limited() - before;
        UnitStatus us = UnitStatus::ok;
        if (mode_ == ControlMode::torque) {
          std::int16_t t = 0;
          us = ac.units.torque_from_si(v, t);
          target = t;
        } else if (mode_ == ControlMode::velocity) {
          std::int32_t t = 0;
          us = ac.units.velocity_from_si(v, t);
          target = t;
        } else {
          std::int32_t t = 0;
          us = ac.units.position_from_si(v, t);
          target = t;
        }
        if (us != UnitStatus::ok) ++counters_.limited_commands;
      } else {
        // Hold: the measured position (no jump on enable) inside the position range, so that no reported
        // position, however wrong, becomes a target beyond a joint limit; zero velocity or torque.
        target = 0;
        double hold = 0.0;
        if (mode_ == ControlMode::position) {
          hold = std::clamp(ac.units.position_to_si(a.position_inc), ac.position.value_min, ac.position.value_max);
          std::int32_t t = 0;
          (void)ac.units.position_from_si(hold, t);
          target = t;
        }
        r.limiter.reset(hold);
        r.limiter_started = false;
      }
      const std::int64_t values[3] = {cw, static_cast<std::int8_t>(op_mode(mode_)), target};
      CanFrame f{};
      if (co::pack_pdo(rpdo_map_, co::kCobRpdo[0] + ac.node, values, config_.fd, f) == co::CodecStatus::ok) {
        if (config_.fd) f.flags |= can_flag::brs;  // data phase at the data bit rate
        queue(f);
      }
    }
    CanFrame sync{};
    (void)co::encode_sync(0, sync);
    queue(sync);
  }
  flush();
  last_output_ = now;
  ++counters_.cycles;
}

ArmInfo CanopenMaster::info() const noexcept {
  ArmInfo i{};
  i.backend_adds_gravity = config_.backend_adds_gravity;
  i.control_period = config_.period;
  // Torque is measured only when a TPDO carries the torque actual value.
  i.measures_torque = false;
  for (const co::PdoMapping* m : {&tpdo1_map_, &tpdo2_map_})
    for (std::size_t k = 0; k < m->count; ++k)
      if (m->entries[k].index == ds::object::torque_actual) i.measures_torque = true;
  return i;
}

Status CanopenMaster::read(JointState& out) noexcept {
  bool stale = false, fault = false;
  for (int i = 0; i < kArmJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const AxisStatus& a = axes_[k];
    const AxisUnits& u = config_.axes[k].units;
    out.q[i] = u.position_to_si(a.position_inc);
    out.qd[i] = u.velocity_to_si(a.velocity_inc_s);
    out.tau[i] = u.torque_to_si(a.torque_per_mille);
    std::uint16_t fl = 0;
    if (a.power == ds::PowerState::operation_enabled) fl |= joint_flag::enabled;
    if (a.power == ds::PowerState::fault || a.power == ds::PowerState::fault_reaction_active) fl |= joint_flag::fault;
    if (a.statusword & ds::sw::warning) fl |= joint_flag::warning;
    if (a.statusword & ds::sw::target_reached) fl |= joint_flag::target_reached;
    if (a.statusword & ds::sw::internal_limit) fl |= joint_flag::position_limit;
    if (!a.seen_tpdo || run_[k].missing_cycles > 0) fl |= joint_flag::stale;
    out.flags[k] = fl;
    out.error_code[k] = a.emcy_code;
    stale = stale || (fl & joint_flag::stale);
    fault = fault || (fl & joint_flag::fault) || a.emcy_code != 0;
  }
  out.stamp = last_input_;
  if (trip_ == TripReason::bus_off) return Status::bus_error;
  if (fault) return Status::fault;
  return stale ? Status::stale : Status::ok;
}

Status CanopenMaster::write(const ArmCommand& command) noexcept {
  if (command.mode != mode_ || !command.value.allFinite()) {
    ++counters_.rejected_commands;
    return Status::invalid_argument;
  }
  if (state() != ArmState::enabled) {
    ++counters_.rejected_commands;
    return Status::not_ready;
  }
  for (int i = 0; i < kArmJoints; ++i) {
    AxisRuntime& r = run_[static_cast<std::size_t>(i)];
    r.command = command.value[i];
    r.has_command = true;
  }
  return Status::ok;
}

Status CanopenMaster::enable(ControlMode mode) noexcept {
  if (mode != ControlMode::position && mode != ControlMode::velocity && mode != ControlMode::torque)
    return Status::invalid_argument;
  if (trip_ != TripReason::none || phase_ == MasterPhase::idle || phase_ == MasterPhase::failed) return Status::not_ready;
  const ArmState s = state();
  if (s == ArmState::quick_stopping || s == ArmState::quick_stopped || s == ArmState::fault) return Status::not_ready;
  if (target_ == ds::Target::disabled) {  // a disable still in progress: wait until every axis confirms
    for (const AxisStatus& a : axes_)
      if (a.power == ds::PowerState::operation_enabled || a.power == ds::PowerState::quick_stop_active)
        return Status::not_ready;
  }
  if (phase_ == MasterPhase::operational && mode != mapped_mode_) {
    // A mode change re-maps RPDO1 in pre-operational, where no SYNC runs: a powered drive's SYNC
    // watchdog would put it in quick stop active, which the master only leaves through disable(), so
    // the arm would stay `enabling` for ever. The change is therefore refused until every axis is off.
    for (const AxisStatus& a : axes_)
      if (a.power == ds::PowerState::operation_enabled || a.power == ds::PowerState::quick_stop_active)
        return Status::not_ready;
  }
  allow_fault_reset_ = false;
  if (phase_ == MasterPhase::operational && mode == mapped_mode_) {
    if (target_ != ds::Target::operation_enabled || mode_ != mode) {
      mode_ = mode;
      target_ = ds::Target::operation_enabled;
      reset_limiters();
    }
    return Status::ok;
  }
  mode_ = mode;
  enable_pending_ = true;
  if (phase_ == MasterPhase::operational) {  // re-map RPDO1 for the new target object
    target_ = ds::Target::disabled;
    build_sdo_plan(mode);
    mapped_mode_ = mode;
    CanFrame f{};
    (void)co::encode_nmt(co::NmtCommand::enter_pre_operational, 0, f);
    queue(f);
    phase_ = MasterPhase::configuring;
    phase_start_ = last_input_;
  }
  return Status::ok;
}

Status CanopenMaster::disable() noexcept {
  trip_ = TripReason::none;
  trip_axis_ = -1;
  cycles_since_trip_ = 0;
  safe_disabled_ = false;
  target_ = ds::Target::disabled;
  allow_fault_reset_ = true;
  enable_pending_ = false;
  late_cycles_ = 0;
  send_fail_cycles_ = 0;
  for (AxisStatus& a : axes_) a.emcy_code = 0;
  return Status::ok;
}

Status CanopenMaster::quick_stop() noexcept {
  if (target_ == ds::Target::operation_enabled) target_ = ds::Target::quick_stop;
  enable_pending_ = false;
  return Status::ok;
}

bool CanopenMaster::safe_state_reached() const noexcept {
  if (!safe_disabled_) return false;
  for (std::size_t i = 0; i < axes_.size(); ++i) {
    if (run_[i].missing_cycles > 0) continue;  // unreachable axis: its own SYNC watchdog stops it
    const ds::PowerState p = axes_[i].power;
    if (p == ds::PowerState::operation_enabled || p == ds::PowerState::quick_stop_active) return false;
  }
  return true;
}

ArmState CanopenMaster::state() const noexcept {
  if (trip_ != TripReason::none) return safe_disabled_ ? ArmState::fault : ArmState::quick_stopping;
  if (phase_ != MasterPhase::operational) return enable_pending_ ? ArmState::enabling : ArmState::disabled;
  for (const AxisStatus& a : axes_)
    if (a.power == ds::PowerState::fault || a.power == ds::PowerState::fault_reaction_active) return ArmState::fault;
  if (target_ == ds::Target::quick_stop) {
    for (const AxisStatus& a : axes_)
      if (a.power != ds::PowerState::quick_stop_active || a.velocity_inc_s != 0) return ArmState::quick_stopping;
    return ArmState::quick_stopped;
  }
  if (target_ == ds::Target::operation_enabled) {
    const auto m = static_cast<std::int8_t>(op_mode(mode_));
    for (const AxisStatus& a : axes_)
      if (a.power != ds::PowerState::operation_enabled || a.mode_display != m) return ArmState::enabling;
    return ArmState::enabled;
  }
  if (enable_pending_) return ArmState::enabling;
  for (const AxisStatus& a : axes_)  // disable() in progress until every axis confirms
    if (a.power == ds::PowerState::operation_enabled || a.power == ds::PowerState::quick_stop_active)
      return ArmState::quick_stopping;
  return ArmState::disabled;
}

}  // namespace retro::hal
