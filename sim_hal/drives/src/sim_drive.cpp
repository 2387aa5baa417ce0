// Simulated CiA 402 drives. See sim_drive.hpp.
#include "retro/sim/drives/sim_drive.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace retro::sim {

namespace co = hal::canopen;
namespace ds = hal::cia402;
using hal::CanFrame;

void IndependentJoints::step(const std::array<JointDemand, hal::kArmJoints>& demand, double dt_s,
                             std::array<JointMeasurement, hal::kArmJoints>& out) noexcept {
  for (std::size_t i = 0; i < hal::kArmJoints; ++i) {
    JointMeasurement& s = state[i];
    const JointDemand& d = demand[i];
    const double qd0 = s.qd;
    if (!d.powered || !(dt_s > 0)) {
      s.qd = 0.0;
      s.tau = 0.0;
    } else if (d.quick_stop) {
      const double dv = quick_stop_decel * dt_s;
      s.qd = std::fabs(s.qd) <= dv ? 0.0 : s.qd - std::copysign(dv, s.qd);
      s.q += s.qd * dt_s;
      s.tau = inertia[i] * (s.qd - qd0) / dt_s + damping[i] * s.qd;
    } else if (d.mode == ds::OperationMode::cyclic_sync_position) {
      const double q1 = d.target;
      s.qd = (q1 - s.q) / dt_s;
      s.q = q1;
      s.tau = inertia[i] * (s.qd - qd0) / dt_s + damping[i] * s.qd;
    } else if (d.mode == ds::OperationMode::cyclic_sync_velocity) {
      s.qd = d.target;
      s.q += s.qd * dt_s;
      s.tau = inertia[i] * (s.qd - qd0) / dt_s + damping[i] * s.qd;
    } else if (d.mode == ds::OperationMode::cyclic_sync_torque) {
      s.tau = d.target;
      s.qd += dt_s * (d.target - damping[i] * s.qd) / inertia[i];
      s.q += s.qd * dt_s;
    } else {
      s.qd = 0.0;
      s.tau = 0.0;
    }
    out[i] = s;
  }
}

SimDrive::SimDrive(const SimDriveConfig& c) noexcept { configure(c); }

void SimDrive::configure(const SimDriveConfig& c) noexcept {
  cfg_ = c;
  std::snprintf(name_.data(), name_.size(), "retro sim drive %u", static_cast<unsigned>(c.node));
  rated_torque_mNm_ = static_cast<std::uint32_t>(std::lround(c.units.rated_torque_Nm * 1000.0));
  reset_communication();
}

void SimDrive::reset_communication() noexcept {
  for (std::size_t k = 0; k < 4; ++k) {
    rpdo_[k] = Pdo{};
    tpdo_[k] = Pdo{};
    rpdo_[k].cob_id = 0x80000000u | (co::kCobRpdo[k] + cfg_.node);
    tpdo_[k].cob_id = 0x80000000u | (co::kCobTpdo[k] + cfg_.node);
  }
  heartbeat_ms_ = 0;
  sdo_ = co::SdoServer{};
}

void SimDrive::push(const CanFrame& f, CanFrame* out, std::size_t capacity, std::size_t& count) noexcept {
  if (silent_) return;
  if (count < capacity) out[count++] = f;
}

void SimDrive::boot(hal::Nanoseconds now, CanFrame* out, std::size_t capacity, std::size_t& count) noexcept {
  reset_communication();
  nmt_ = co::NmtState::pre_operational;
  if (power_ != ds::PowerState::fault) power_ = ds::PowerState::switch_on_disabled;
  statusword_ = ds::encode_statusword(power_);
  last_heartbeat_ = now;
  last_sync_ = now;
  watchdog_stop_ = false;
  CanFrame f{};
  (void)co::encode_heartbeat(cfg_.node, co::NmtState::boot_up, f);
  push(f, out, capacity, count);
}

SimDrive::Entry SimDrive::find(std::uint16_t index, std::uint8_t sub) noexcept {
  auto e = [](void* p, std::uint8_t size, bool w, bool rx, bool tx, bool sgn) { return Entry{p, size, w, rx, tx, sgn}; };
  if (index >= 0x6000 && sub != 0) return Entry{};
  switch (index) {
    case 0x1000: return sub == 0 ? e(&device_type_, 4, false, false, false, false) : Entry{};
    case 0x1001: return sub == 0 ? e(&error_register_, 1, false, false, true, false) : Entry{};
    case 0x1017: return sub == 0 ? e(&heartbeat_ms_, 2, true, false, false, false) : Entry{};
    case ds::object::controlword: return e(&controlword_, 2, true, true, false, false);
    case ds::object::statusword: return e(&statusword_, 2, false, false, true, false);
    case ds::object::error_code: return e(&error_code_, 2, false, false, true, false);
    case ds::object::modes_of_operation: return e(&mode_, 1, true, true, false, true);
    case ds::object::modes_display: return e(&mode_display_, 1, false, false, true, true);
    case ds::object::position_actual: return e(&position_, 4, false, false, true, true);
    case ds::object::velocity_actual: return e(&velocity_, 4, false, false, true, true);
    case ds::object::target_torque: return e(&target_torque_, 2, true, true, false, true);
    case ds::object::rated_torque: return e(&rated_torque_mNm_, 4, false, false, false, false);
    case ds::object::torque_actual: return e(&torque_, 2, false, false, true, true);
    case ds::object::target_position: return e(&target_position_, 4, true, true, false, true);
    case ds::object::target_velocity: return e(&target_velocity_, 4, true, true, false, true);
    case ds::object::supported_modes: return e(&supported_modes_, 4, false, false, false, false);
    default: return Entry{};
  }
}

std::uint32_t SimDrive::read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t capacity,
                             std::size_t& size) noexcept {
  std::uint8_t tmp[4] = {};
  std::size_t n = 0;
  if (index == ds::object301::device_name) {
    if (sub != 0) return co::sdo_abort::no_subindex;
    n = std::strlen(name_.data());
    if (n > capacity) return co::sdo_abort::out_of_memory;
    std::memcpy(out, name_.data(), n);
    size = n;
    return 0;
  }
  const bool comm = (index & 0xFE00u) == 0x1400u || (index & 0xFE00u) == 0x1800u;
  const bool map = (index & 0xFE00u) == 0x1600u || (index & 0xFE00u) == 0x1A00u;
  if (comm || map) {
    const std::size_t k = index & 0x1FFu;
    if (k > 3) return co::sdo_abort::no_object;
    Pdo& p = ((index & 0x0800u) != 0 ? tpdo_ : rpdo_)[k];  // 0x14xx/0x16xx rx, 0x18xx/0x1Axx tx
    if (comm) {
      if (sub == 0) { tmp[0] = 2; n = 1; }
      else if (sub == 1) { co::put_u32(tmp, p.cob_id); n = 4; }
      else if (sub == 2) { tmp[0] = p.transmission; n = 1; }
      else return co::sdo_abort::no_subindex;
    } else {
      if (sub == 0) { tmp[0] = p.map.count; n = 1; }
      else if (sub <= co::kPdoMaxEntries) { co::put_u32(tmp, co::mapping_word(p.map.entries[sub - 1u])); n = 4; }
      else return co::sdo_abort::no_subindex;
    }
  } else {
    const Entry en = find(index, sub);
    if (en.ptr == nullptr) return index >= 0x6000 && find(index, 0).ptr ? co::sdo_abort::no_subindex : co::sdo_abort::no_object;
    std::memcpy(tmp, en.ptr, en.size);  // little-endian host
    n = en.size;
  }
  if (n > capacity) return co::sdo_abort::out_of_memory;
  std::memcpy(out, tmp, n);
  size = n;
  return 0;
}

std::uint32_t SimDrive::write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* in, std::size_t size) noexcept {
  const bool comm = (index & 0xFE00u) == 0x1400u || (index & 0xFE00u) == 0x1800u;
  const bool map = (index & 0xFE00u) == 0x1600u || (index & 0xFE00u) == 0x1A00u;
  if (comm || map) {
    const std::size_t k = index & 0x1FFu;
    if (k > 3) return co::sdo_abort::no_object;
    const bool tx = (index & 0x0800u) != 0;
    Pdo& p = (tx ? tpdo_ : rpdo_)[k];
    if (comm) {
      if (sub == 1) {
        if (size != 4) return co::sdo_abort::length_mismatch;
        const std::uint32_t v = co::get_u32(in);
        if ((v & 0x7FFu) != ((tx ? co::kCobTpdo[k] : co::kCobRpdo[k]) + cfg_.node)) return co::sdo_abort::value_range;
        p.cob_id = v;
        return 0;
      }
      if (sub == 2) {
        if (size != 1) return co::sdo_abort::length_mismatch;
        if (in[0] == 0 || in[0] > 240) return co::sdo_abort::value_range;  // synchronous types only
        p.transmission = in[0];
        return 0;
      }
      return sub == 0 ? co::sdo_abort::read_only : co::sdo_abort::no_subindex;
    }
    if (!(p.cob_id & 0x80000000u)) return co::sdo_abort::device_state;  // PDO must be disabled first
    if (sub == 0) {
      if (size != 1) return co::sdo_abort::length_mismatch;
      if (in[0] > co::kPdoMaxEntries) return co::sdo_abort::value_range;
      co::PdoMapping m = p.map;
      m.count = in[0];
      if (!m.valid(hal::kCanFdMaxData)) return co::sdo_abort::pdo_too_long;
      p.map = m;
      return 0;
    }
    if (sub > co::kPdoMaxEntries) return co::sdo_abort::no_subindex;
    if (p.map.count != 0) return co::sdo_abort::device_state;
    if (size != 4) return co::sdo_abort::length_mismatch;
    const co::PdoEntry pe = co::from_mapping_word(co::get_u32(in));
    const Entry en = find(pe.index, pe.subindex);
    if (en.ptr == nullptr) return co::sdo_abort::no_object;
    if (!(tx ? en.tx_mappable : en.rx_mappable) || pe.bits != en.size * 8u) return co::sdo_abort::cannot_map;
    p.map.entries[sub - 1u] = pe;
    return 0;
  }
  if (index == ds::object301::device_name) return co::sdo_abort::read_only;
  const Entry en = find(index, sub);
  if (en.ptr == nullptr) return co::sdo_abort::no_object;
  if (!en.writable) return co::sdo_abort::read_only;
  if (size != en.size) return size > en.size ? co::sdo_abort::length_too_high : co::sdo_abort::length_too_low;
  if (index == 0x1017) {
    heartbeat_ms_ = co::get_u16(in);
    return 0;
  }
  if (index == ds::object::modes_of_operation) {
    const auto m = static_cast<std::int8_t>(in[0]);
    if (m != 8 && m != 9 && m != 10) return co::sdo_abort::value_range;
  }
  std::memcpy(en.ptr, in, en.size);
  return 0;
}

void SimDrive::apply_rpdo(const Pdo& p, const CanFrame& f) noexcept {
  std::uint64_t raw[co::kPdoMaxEntries] = {};
  if (co::unpack_pdo(p.map, f, raw) != co::CodecStatus::ok) return;  // wrong length: ignored (CiA 301)
  for (std::size_t i = 0; i < p.map.count; ++i) {
    const Entry en = find(p.map.entries[i].index, p.map.entries[i].subindex);
    if (en.ptr == nullptr) continue;
    if (p.map.entries[i].index == ds::object::modes_of_operation) {
      const auto m = static_cast<std::int8_t>(raw[i]);
      if (m != 8 && m != 9 && m != 10) continue;
    }
    std::memcpy(en.ptr, &raw[i], en.size);
  }
}

bool SimDrive::on_frame(const CanFrame& f, hal::Nanoseconds now, CanFrame* out, std::size_t capacity,
                        std::size_t& count) noexcept {
  if (silent_) return false;
  const co::FrameClass c = co::classify(f);
  switch (c.kind) {
    case co::FrameKind::nmt: {
      co::NmtCommand cmd{};
      std::uint8_t node = 0;
      if (co::decode_nmt(f, cmd, node) != co::CodecStatus::ok || (node != 0 && node != cfg_.node)) return false;
      switch (cmd) {
        case co::NmtCommand::start: nmt_ = co::NmtState::operational; break;
        case co::NmtCommand::stop: nmt_ = co::NmtState::stopped; break;
        case co::NmtCommand::enter_pre_operational: nmt_ = co::NmtState::pre_operational; break;
        case co::NmtCommand::reset_node:
        case co::NmtCommand::reset_communication: boot(now, out, capacity, count); return false;
      }
      if (nmt_ != co::NmtState::operational && power_ == ds::PowerState::operation_enabled)
        power_ = ds::PowerState::quick_stop_active;  // communication left operational: stop the axis
      return false;
    }
    case co::FrameKind::sdo_rx: {
      if (c.node != cfg_.node || nmt_ == co::NmtState::stopped) return false;
      CanFrame a{};
      if (sdo_.on_frame(cfg_.node, f, *this, a)) push(a, out, capacity, count);
      return false;
    }
    case co::FrameKind::rpdo: {
      if (c.node != cfg_.node || nmt_ != co::NmtState::operational) return false;
      const Pdo& p = rpdo_[c.pdo_number - 1u];
      if ((p.cob_id & 0x80000000u) || (p.cob_id & 0x7FFu) != f.id) return false;
      apply_rpdo(p, f);  // synchronous: latched values act at the next SYNC (here: applied now, read at SYNC)
      return false;
    }
    case co::FrameKind::sync: {
      if (nmt_ != co::NmtState::operational) return false;
      ++syncs_;
      last_sync_ = now;
      if (watchdog_stop_) return true;
      const ds::PowerState before = power_;
      power_ = ds::drive_transition(power_, controlword_, previous_controlword_, fault_present_);
      previous_controlword_ = controlword_;
      if (power_ == ds::PowerState::operation_enabled && before != ds::PowerState::operation_enabled) mode_display_ = mode_;
      if (power_ == ds::PowerState::operation_enabled) mode_display_ = mode_;
      return true;
    }
    default: return false;
  }
}

JointDemand SimDrive::demand() const noexcept {
  JointDemand d{};
  d.mode = static_cast<ds::OperationMode>(mode_display_);
  d.powered = power_ == ds::PowerState::operation_enabled || power_ == ds::PowerState::quick_stop_active;
  d.quick_stop = power_ == ds::PowerState::quick_stop_active;
  const hal::AxisUnits& u = cfg_.units;
  switch (d.mode) {
    case ds::OperationMode::cyclic_sync_position: d.target = u.position_to_si(target_position_); break;
    case ds::OperationMode::cyclic_sync_velocity: d.target = u.velocity_to_si(target_velocity_); break;
    case ds::OperationMode::cyclic_sync_torque: d.target = u.torque_to_si(target_torque_); break;
    default: d.powered = d.powered && d.quick_stop; break;
  }
  return d;
}

void SimDrive::after_sync(const JointMeasurement& m, CanFrame* out, std::size_t capacity, std::size_t& count) noexcept {
  meas_ = m;
  const hal::AxisUnits& u = cfg_.units;
  (void)u.position_from_si(m.q, position_);
  (void)u.velocity_from_si(m.qd, velocity_);
  (void)u.torque_from_si(m.tau, torque_);
  statusword_ = static_cast<std::uint16_t>(ds::encode_statusword(power_) | ds::sw::remote);
  if (power_ == ds::PowerState::operation_enabled && std::abs(velocity_) < 16) statusword_ |= ds::sw::target_reached;
  if (nmt_ != co::NmtState::operational) return;
  for (std::size_t k = 0; k < 4; ++k) {
    const Pdo& p = tpdo_[k];
    if ((p.cob_id & 0x80000000u) || p.map.count == 0) continue;
    std::int64_t values[co::kPdoMaxEntries] = {};
    for (std::size_t i = 0; i < p.map.count; ++i) {
      const Entry en = find(p.map.entries[i].index, p.map.entries[i].subindex);
      std::int64_t v = 0;
      if (en.ptr != nullptr) {
        switch (en.size) {
          case 1: v = en.is_signed ? *static_cast<std::int8_t*>(en.ptr) : *static_cast<std::uint8_t*>(en.ptr); break;
          case 2: v = en.is_signed ? *static_cast<std::int16_t*>(en.ptr) : *static_cast<std::uint16_t*>(en.ptr); break;
          default: v = en.is_signed ? *static_cast<std::int32_t*>(en.ptr) : *static_cast<std::uint32_t*>(en.ptr); break;
        }
      }
      values[i] = v;
    }
    CanFrame f{};
    const bool fd = p.map.bytes() > hal::kCanMaxData;
    if (co::pack_pdo(p.map, p.cob_id & 0x7FFu, values, fd, f) != co::CodecStatus::ok) continue;
    if (fd) f.flags |= hal::can_flag::brs;
    if (bad_length_ && k == 0 && f.len > 0) --f.len;
    push(f, out, capacity, count);
  }
}

void SimDrive::poll(hal::Nanoseconds now, CanFrame* out, std::size_t capacity, std::size_t& count) noexcept {
  if (nmt_ == co::NmtState::boot_up) return;
  if (heartbeat_on_ && heartbeat_ms_ != 0 &&
      now - last_heartbeat_ >= static_cast<hal::Nanoseconds>(heartbeat_ms_) * 1'000'000) {
    last_heartbeat_ = now;
    CanFrame f{};
    (void)co::encode_heartbeat(cfg_.node, nmt_, f);
    push(f, out, capacity, count);
  }
  if (power_ == ds::PowerState::operation_enabled && now - last_sync_ > cfg_.sync_timeout) {
    power_ = ds::PowerState::quick_stop_active;  // lost the master: stop by ourselves
    watchdog_stop_ = true;
  }
}

void SimDrive::inject_fault(std::uint16_t emcy_code, CanFrame* out, std::size_t capacity, std::size_t& count) noexcept {
  fault_present_ = true;
  error_code_ = emcy_code;
  error_register_ = 0x01;
  power_ = ds::drive_transition(power_, controlword_, previous_controlword_, true);
  co::Emcy e{};
  e.code = emcy_code;
  e.error_register = error_register_;
  CanFrame f{};
  if (co::encode_emcy(cfg_.node, e, f) == co::CodecStatus::ok) push(f, out, capacity, count);
}

SimDriveSet::SimDriveSet(hal::CanTransport& bus, const std::array<SimDriveConfig, hal::kArmJoints>& configs,
                         JointPlant* plant) noexcept
    : bus_(bus), plant_(plant != nullptr ? plant : &joints_) {
  for (std::size_t i = 0; i < hal::kArmJoints; ++i) drives_[i].configure(configs[i]);
}

void SimDriveSet::send_pending() noexcept {
  if (tx_count_ == 0) return;
  std::size_t sent = 0;
  (void)bus_.send(tx_.data(), tx_count_, sent);
  tx_count_ = 0;
}

void SimDriveSet::boot(hal::Nanoseconds now) noexcept {
  for (SimDrive& d : drives_) d.boot(now, tx_.data(), tx_.size(), tx_count_);
  last_sync_ = now;
  send_pending();
}

std::size_t SimDriveSet::poll(hal::Nanoseconds now) noexcept {
  std::size_t handled = 0;
  for (int batch = 0; batch < 16; ++batch) {
    std::size_t n = 0;
    (void)bus_.receive(rx_.data(), rx_.size(), n);
    for (std::size_t k = 0; k < n; ++k) {
      bool sync = false;
      for (SimDrive& d : drives_) sync = d.on_frame(rx_[k], now, tx_.data(), tx_.size(), tx_count_) || sync;
      if (sync) {
        std::array<JointDemand, hal::kArmJoints> demand{};
        for (std::size_t i = 0; i < hal::kArmJoints; ++i) demand[i] = drives_[i].demand();
        const double dt = last_sync_ != 0 ? hal::to_seconds(now - last_sync_) : 0.0;
        last_sync_ = now;
        plant_->step(demand, dt > 0 ? dt : 1e-3, meas_);
        if (!plant_->healthy() && !plant_failed_) {
          plant_failed_ = true;
          for (SimDrive& d : drives_) d.inject_fault(0x6000, tx_.data(), tx_.size(), tx_count_);
        }
        for (std::size_t i = 0; i < hal::kArmJoints; ++i) drives_[i].after_sync(meas_[i], tx_.data(), tx_.size(), tx_count_);
      }
      if (tx_count_ > tx_.size() - 32) send_pending();
    }
    handled += n;
    if (n < rx_.size()) break;
  }
  for (SimDrive& d : drives_) d.poll(now, tx_.data(), tx_.size(), tx_count_);
  send_pending();
  return handled;
}

void SimDriveSet::inject_fault(int axis, std::uint16_t code) noexcept {
  drives_[static_cast<std::size_t>(axis)].inject_fault(code, tx_.data(), tx_.size(), tx_count_);
  send_pending();
}

}  // namespace retro::sim
