// Fuzz target: sequences of received CAN frames (and arm API calls) into the CANopen master's receive
// path (hal/src/canopen_master.cpp) over an in-memory transport.
//
// Input: [start byte] then operations, each an opcode byte (low 3 bits):
//   0..3  one frame record (fuzz_frames.hpp), received at the next cycle
//   4     one cycle: [env] (bits 0-1: send ok / would_block / interface_down / ok; bit 2: receive fails;
//         bits 3-7: cycle spacing, mostly one period); cycle_input, then cycle_output
//   5     an arm call: [sel] enable(mode) / disable() / quick_stop() / write(7 doubles or small values)
//   6     TPDOs of all seven axes: [statusword u16][mode i8][position i32][velocity i32][torque i16]
//   7     heartbeats of all seven axes: [state]
// Start byte bits 0-1: 0 fresh start classic, 1 fresh start CAN FD, 2/3 from a snapshot of a master that
// seven simulated drives brought to `enabled` (classic / FD), so that short inputs reach the operational
// paths. After the input, 64 silent cycles follow (a bus that went quiet must end in the safe state).
//
// Invariants checked after every step, besides ASan/UBSan:
//   * the master sends only well-formed NMT, SYNC, RPDO and SDO-request frames;
//   * once tripped, every RPDO carries quick stop (0x0002) or disable voltage (0x0000), and only
//     disable voltage after quick_stop_cycles; enable() and write() are refused until disable();
//   * state() == enabled only when operational and not tripped; quick_stopped only when every axis
//     reports quick stop active and zero velocity; fault / quick_stopping while tripped;
//   * read() never returns a non-finite value; write() refuses non-finite values;
//   * phase, state and trip reason are always one of the documented values;
//   * every RPDO target (position, velocity or torque) lies inside the axis's limiter range (to the
//     rounding), whatever positions the drives reported and whatever was written;
//   * a master that was operational and then hears nothing trips and reaches the safe state within
//     stale_limit_cycles + quick_stop_cycles + 3 cycles.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <vector>

#include "../can/can_test_rig.hpp"
#include "fuzz_frames.hpp"
#include "fuzz_support.hpp"
#include "retro/hal/linux/canopen_master.hpp"
#include "retro/sim/drives/memory_can_bus.hpp"
#include "retro/sim/drives/sim_drive.hpp"

namespace {

using namespace retro;
using namespace retro::hal;
namespace co = retro::hal::canopen;
namespace ds = retro::hal::cia402;
using retro::fuzz::Reader;

constexpr Nanoseconds kPeriod = 1'000'000;

// The axes, master configuration and drive configurations of the CAN tests (tests/can/can_test_rig.hpp),
// so that the fuzzed master is the one the tests check.
CanopenMasterConfig fuzz_config(bool fd) { return retro::test::test_master_config(fd); }

// The master's transport: forwards to a memory bus while a snapshot boots, else serves the fuzzed
// frames and checks everything the master sends.
class FuzzBus final : public CanTransport {
 public:
  CanTransport* forward = nullptr;
  CanStatus send_mode = CanStatus::ok;  // ok, would_block (nothing sent) or interface_down
  bool receive_fails = false;
  std::array<CanFrame, 1024> rx{};
  std::size_t rx_count = 0, rx_pos = 0;
  std::array<CanFrame, 256> sent{};
  std::size_t sent_count = 0;

  CanStatus send(const CanFrame* frames, std::size_t n, std::size_t& done) noexcept override {
    for (std::size_t i = 0; i < n; ++i) check_sent(frames[i]);
    if (forward != nullptr) return forward->send(frames, n, done);
    done = 0;
    if (send_mode != CanStatus::ok) return send_mode;
    for (; done < n; ++done)
      if (sent_count < sent.size()) sent[sent_count++] = frames[done];
    return CanStatus::ok;
  }
  CanStatus receive(CanFrame* out, std::size_t capacity, std::size_t& count) noexcept override {
    if (forward != nullptr) {
      const CanStatus s = forward->receive(out, capacity, count);
      if (record != nullptr)
        for (std::size_t i = 0; i < count; ++i) record_op(0, &out[i]);
      return s;
    }
    count = 0;
    if (receive_fails) return CanStatus::io_error;
    while (count < capacity && rx_pos < rx_count) out[count++] = rx[rx_pos++];
    return CanStatus::ok;
  }
  // Seed writer only: appends what the master received (and the calls made) as input operations.
  std::vector<std::uint8_t>* record = nullptr;
  void record_op(std::uint8_t op, const CanFrame* f = nullptr, std::uint8_t arg = 0) {
    std::uint8_t buf[80];
    std::size_t n = 0;
    buf[n++] = op;
    if (f != nullptr) n = retro::fuzz::write_frame(*f, buf, n);
    else buf[n++] = arg;
    record->insert(record->end(), buf, buf + n);
  }
  void push(const CanFrame& f) noexcept {
    if (rx_pos == rx_count) rx_pos = rx_count = 0;
    if (rx_count < rx.size()) rx[rx_count++] = f;
  }

 private:
  static void check_sent(const CanFrame& f) noexcept {
    RETRO_FUZZ_CHECK(is_well_formed(f));
    const co::FrameKind k = co::classify(f).kind;
    RETRO_FUZZ_CHECK(k == co::FrameKind::nmt || k == co::FrameKind::sync || k == co::FrameKind::rpdo ||
                     k == co::FrameKind::sdo_rx);
  }
};

FuzzBus& fuzz_bus() {
  static FuzzBus bus;
  return bus;
}

// A master booted and enabled (position mode) by seven simulated drives; copied for every input.
struct Snapshot {
  std::optional<CanopenMaster> master;
  Nanoseconds t = kPeriod;
  std::array<CanFrame, 64> pending{};
  std::size_t pending_count = 0;
};
Snapshot make_snapshot(bool fd) {
  Snapshot s;
  FuzzBus& fb = fuzz_bus();
  static sim::MemoryCanBus mem[2];
  sim::MemoryCanBus& bus = mem[fd ? 1 : 0];
  const std::array<sim::SimDriveConfig, kArmJoints> dc = retro::test::test_drive_configs();
  sim::SimDriveSet drives(bus.endpoint(1), dc);
  fb.forward = &bus.endpoint(0);
  s.master.emplace(fb, fuzz_config(fd));
  CanopenMaster& m = *s.master;
  RETRO_FUZZ_CHECK(m.start(s.t) == Status::ok);
  drives.boot(s.t);
  bool enable_sent = false;
  for (int i = 0; i < 2000 && m.state() != ArmState::enabled; ++i) {
    m.cycle_input(s.t);
    if (!enable_sent && m.phase() == MasterPhase::operational) {
      RETRO_FUZZ_CHECK(m.enable(ControlMode::position) == Status::ok);
      enable_sent = true;
    }
    m.cycle_output(s.t);
    drives.poll(s.t);
    s.t += kPeriod;
  }
  RETRO_FUZZ_CHECK(m.state() == ArmState::enabled);
  // The drives' answers to the last SYNC: received by the first fuzzed cycle of every input.
  (void)bus.endpoint(0).receive(s.pending.data(), s.pending.size(), s.pending_count);
  fb.forward = nullptr;
  return s;
}

struct Checker {
  CanopenMaster& m;
  FuzzBus& bus;
  const CanopenMasterConfig& cfg;

  void check_state() const {
    RETRO_FUZZ_CHECK(static_cast<int>(m.phase()) <= static_cast<int>(MasterPhase::failed));
    RETRO_FUZZ_CHECK(static_cast<int>(m.trip_reason()) <= static_cast<int>(TripReason::foreign_master));
    const ArmState s = m.state();
    RETRO_FUZZ_CHECK(static_cast<int>(s) <= static_cast<int>(ArmState::fault));
    const bool tripped = m.trip_reason() != TripReason::none;
    if (tripped) RETRO_FUZZ_CHECK(s == ArmState::quick_stopping || s == ArmState::fault);
    if (s == ArmState::enabled) RETRO_FUZZ_CHECK(!tripped && m.phase() == MasterPhase::operational);
    if (s == ArmState::quick_stopped) {
      for (int i = 0; i < kArmJoints; ++i) {
        RETRO_FUZZ_CHECK(m.axis(i).power == ds::PowerState::quick_stop_active);
        RETRO_FUZZ_CHECK(m.axis(i).velocity_inc_s == 0);
      }
    }
    JointState js{};
    const Status rs = m.read(js);
    RETRO_FUZZ_CHECK(rs == Status::ok || rs == Status::stale || rs == Status::fault || rs == Status::bus_error);
    RETRO_FUZZ_CHECK(js.q.allFinite() && js.qd.allFinite() && js.tau.allFinite());
    if (m.trip_reason() == TripReason::bus_off) RETRO_FUZZ_CHECK(rs == Status::bus_error);
  }

  // The target of an RPDO1 (controlword u16, mode i8, then the target: i32 position or velocity, i16
  // torque) is inside the axis's limiter range, whatever was received or written: at most half an
  // increment (the rounding) beyond it.
  void check_target(const CanFrame& f, std::uint8_t node) const {
    if (node < 1 || node > kArmJoints || f.len < 5) return;
    const AxisConfig& a = cfg.axes[static_cast<std::size_t>(node - 1)];
    const auto mode = static_cast<std::int8_t>(f.data[2]);
    if (mode == 8 && f.len >= 7) {
      const double q = a.units.position_to_si(static_cast<std::int32_t>(co::get_u32(&f.data[3])));
      const double tol = a.units.rad_per_increment();
      RETRO_FUZZ_CHECK(q >= a.position.value_min - tol && q <= a.position.value_max + tol);
    } else if (mode == 9 && f.len >= 7) {
      const double v = a.units.velocity_to_si(static_cast<std::int32_t>(co::get_u32(&f.data[3])));
      const double tol = a.units.rad_per_increment();
      RETRO_FUZZ_CHECK(v >= a.velocity.value_min - tol && v <= a.velocity.value_max + tol);
    } else if (mode == 10) {
      const double t = a.units.torque_to_si(static_cast<std::int16_t>(co::get_u16(&f.data[3])));
      const double tol = a.units.joint_Nm_per_mille();
      RETRO_FUZZ_CHECK(t >= a.torque.value_min - tol && t <= a.torque.value_max + tol);
    }
  }

  // Every RPDO1 sent since the last call: while tripped, quick stop or disable voltage only.
  void check_sent(bool tripped_before, int cycles_since_trip_before) const {
    for (std::size_t i = 0; i < bus.sent_count; ++i) {
      const CanFrame& f = bus.sent[i];
      const co::FrameClass c = co::classify(f);
      if (c.kind != co::FrameKind::rpdo) continue;
      RETRO_FUZZ_CHECK(c.pdo_number == 1 && f.len >= 2);
      const std::uint16_t cw = co::get_u16(&f.data[0]);
      check_target(f, c.node);
      if (tripped_before) {
        RETRO_FUZZ_CHECK(cw == ds::cw::quick_stop || cw == ds::cw::disable_voltage);
        if (cycles_since_trip_before >= cfg.quick_stop_cycles) RETRO_FUZZ_CHECK(cw == ds::cw::disable_voltage);
      }
    }
    bus.sent_count = 0;
  }

  void cycle(Nanoseconds now) const {
    m.cycle_input(now);
    check_state();
    const bool tripped = m.trip_reason() != TripReason::none;
    const int since = m.cycles_since_trip();
    bus.sent_count = 0;
    m.cycle_output(now);
    check_sent(tripped, since);
    check_state();
    if (tripped && m.trip_reason() != TripReason::none && m.cycles_since_trip() > cfg.quick_stop_cycles)
      RETRO_FUZZ_CHECK(m.state() == ArmState::fault);
  }

  void api(Reader& in) const {
    const std::uint8_t sel = in.u8();
    const bool tripped = m.trip_reason() != TripReason::none;
    switch (sel % 6) {
      case 0: {
        const std::uint8_t mode = static_cast<std::uint8_t>((sel >> 3) % 4);  // 3: not a mode
        const Status s = m.enable(static_cast<ControlMode>(mode));
        if (mode == 3) RETRO_FUZZ_CHECK(s == Status::invalid_argument);
        else if (tripped) RETRO_FUZZ_CHECK(s == Status::not_ready);
        break;
      }
      case 1: RETRO_FUZZ_CHECK(m.disable() == Status::ok); break;
      case 2: RETRO_FUZZ_CHECK(m.quick_stop() == Status::ok); break;
      default: {
        ArmCommand c{};
        c.mode = static_cast<ControlMode>((sel >> 3) % 3);
        const bool raw = (sel & 0x80u) != 0;
        for (int i = 0; i < kArmJoints; ++i)
          c.value[i] = raw ? in.f64() : (static_cast<std::int8_t>(in.u8()) / 32.0);
        const Status s = m.write(c);
        if (!c.value.allFinite()) RETRO_FUZZ_CHECK(s == Status::invalid_argument);
        if (tripped) RETRO_FUZZ_CHECK(s != Status::ok);
        if (s == Status::ok) RETRO_FUZZ_CHECK(m.state() == ArmState::enabled);
        break;
      }
    }
    check_state();
  }
};

void push_all_tpdos(FuzzBus& bus, bool fd, Reader& in) {
  const std::uint16_t sw = in.u16();
  const auto mode = static_cast<std::int8_t>(in.u8());
  const auto pos = static_cast<std::int32_t>(in.u32());
  const auto vel = static_cast<std::int32_t>(in.u32());
  const auto tq = static_cast<std::int16_t>(in.u16());
  for (std::uint8_t node = 1; node <= kArmJoints; ++node) {
    CanFrame f{};
    co::PdoMapping m1{};
    m1.entries[0] = co::from_mapping_word(0x60410010u);
    m1.entries[1] = co::from_mapping_word(0x60610008u);
    m1.entries[2] = co::from_mapping_word(0x60640020u);
    m1.count = 3;
    if (fd) {
      m1.entries[3] = co::from_mapping_word(0x606C0020u);
      m1.entries[4] = co::from_mapping_word(0x60770010u);
      m1.count = 5;
    }
    const std::int64_t v1[5] = {sw, mode, pos, vel, tq};
    if (co::pack_pdo(m1, co::kCobTpdo[0] + node, v1, fd, f) == co::CodecStatus::ok) bus.push(f);
    if (fd) continue;
    co::PdoMapping m2{};
    m2.entries[0] = co::from_mapping_word(0x606C0020u);
    m2.entries[1] = co::from_mapping_word(0x60770010u);
    m2.count = 2;
    const std::int64_t v2[2] = {vel, tq};
    if (co::pack_pdo(m2, co::kCobTpdo[1] + node, v2, false, f) == co::CodecStatus::ok) bus.push(f);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Snapshot snapshots[2] = {make_snapshot(false), make_snapshot(true)};
  static const CanopenMasterConfig configs[2] = {fuzz_config(false), fuzz_config(true)};
  static std::optional<CanopenMaster> master;

  Reader in(data, size);
  const std::uint8_t start = in.u8();
  const bool fd = (start & 1u) != 0;
  FuzzBus& bus = fuzz_bus();
  bus.forward = nullptr;
  bus.send_mode = CanStatus::ok;
  bus.receive_fails = false;
  bus.rx_count = bus.rx_pos = 0;
  bus.sent_count = 0;
  Nanoseconds t = kPeriod;
  if (start & 2u) {
    const Snapshot& s = snapshots[fd ? 1 : 0];
    master.emplace(*s.master);  // same transport (the FuzzBus), same state
    t = s.t;
    for (std::size_t i = 0; i < s.pending_count; ++i) bus.push(s.pending[i]);
  } else {
    master.emplace(bus, configs[fd ? 1 : 0]);
    RETRO_FUZZ_CHECK(master->start(t) == Status::ok);
    bus.sent_count = 0;
  }
  CanopenMaster& m = *master;
  const Checker check{m, bus, configs[fd ? 1 : 0]};
  check.check_state();

  int cycles = 0;
  while (!in.empty() && cycles < 4000) {
    const std::uint8_t op = in.u8();
    switch (op & 7u) {
      case 0: case 1: case 2: case 3: bus.push(retro::fuzz::read_frame(in)); break;
      case 4: {
        const std::uint8_t env = in.u8();
        const std::uint8_t send = env & 3u;
        bus.send_mode = send == 1 ? CanStatus::would_block : send == 2 ? CanStatus::interface_down : CanStatus::ok;
        bus.receive_fails = (env & 4u) != 0;
        const std::uint8_t spacing = env >> 3;
        static constexpr Nanoseconds kSpacing[4] = {2 * kPeriod, 3 * kPeriod / 2, 10 * kPeriod, 100 * kPeriod};
        t += spacing < 28 ? kPeriod : kSpacing[spacing - 28];
        check.cycle(t);
        ++cycles;
        break;
      }
      case 5: check.api(in); break;
      case 6: push_all_tpdos(bus, fd, in); break;
      default: {
        const std::uint8_t st = in.u8();
        for (std::uint8_t node = 1; node <= kArmJoints; ++node) {
          CanFrame f{};
          f.id = co::kCobHeartbeat + node;
          f.len = 1;
          f.data[0] = st;
          bus.push(f);
        }
        break;
      }
    }
  }

  // The bus goes quiet: whatever state the input left, an operational master must trip and reach the
  // safe state (every RPDO disable voltage) within stale_limit_cycles + quick_stop_cycles + 3 cycles.
  bus.send_mode = CanStatus::ok;
  bus.receive_fails = false;
  bus.rx_count = bus.rx_pos = 0;
  const CanopenMasterConfig& cfg = configs[fd ? 1 : 0];
  const bool was_operational = m.phase() == MasterPhase::operational;
  const int quiet = cfg.stale_limit_cycles + cfg.quick_stop_cycles + 3;
  for (int i = 0; i < quiet + 1; ++i) {
    t += kPeriod;
    check.cycle(t);
  }
  if (was_operational) {
    RETRO_FUZZ_CHECK(m.trip_reason() != TripReason::none);
    RETRO_FUZZ_CHECK(m.state() == ArmState::fault);
    for (int i = 0; i < kArmJoints; ++i) RETRO_FUZZ_CHECK(m.axis(i).controlword == ds::cw::disable_voltage);
  }
  return 0;
}

#ifdef RETRO_FUZZ_SEED_WRITER
// Seed writer (target fuzz_canopen_master_seed_writer, not built by default): records what a master
// receives from seven simulated drives while it boots, enables, follows commands, quick-stops,
// re-maps to velocity mode, and trips on an injected drive fault, as inputs of this target
// (fresh start, classic and FD). Usage: fuzz_canopen_master_seed_writer <corpus dir>.
#include <fstream>
#include <string>

namespace {
void write_seed(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

enum class Story { boot_enable_move_quick_stop, remap_velocity, drive_fault };

std::vector<std::uint8_t> record_story(bool fd, Story story) {
  std::vector<std::uint8_t> rec;
  rec.push_back(fd ? 1 : 0);  // fresh start
  FuzzBus& fb = fuzz_bus();
  sim::MemoryCanBus bus;
  const std::array<sim::SimDriveConfig, kArmJoints> dc = retro::test::test_drive_configs();
  sim::SimDriveSet drives(bus.endpoint(1), dc);
  fb.forward = &bus.endpoint(0);
  fb.record = &rec;
  CanopenMaster m(fb, fuzz_config(fd));
  Nanoseconds t = kPeriod;
  (void)m.start(t);
  drives.boot(t);
  auto cycle = [&] {
    t += kPeriod;
    m.cycle_input(t);
    m.cycle_output(t);
    fb.record_op(4, nullptr, 0);
    drives.poll(t);
  };
  auto call = [&](std::uint8_t sel) { fb.record_op(5, nullptr, sel); };
  for (int i = 0; i < 1000 && m.phase() != MasterPhase::operational; ++i) cycle();
  call(0);
  (void)m.enable(ControlMode::position);
  for (int i = 0; i < 200 && m.state() != ArmState::enabled; ++i) cycle();
  switch (story) {
    case Story::boot_enable_move_quick_stop: {
      for (int k = 0; k < 20; ++k) {
        // write(): sel 3 (position mode, small values), then 7 bytes of value/32 rad
        JointState js{};
        (void)m.read(js);
        call(3);
        ArmCommand c{};
        c.mode = ControlMode::position;
        for (int i = 0; i < kArmJoints; ++i) {
          const auto b = static_cast<std::int8_t>(js.q[i] * 32.0 + (k > 10 ? 1 : 0));
          rec.push_back(static_cast<std::uint8_t>(b));
          c.value[i] = b / 32.0;
        }
        (void)m.write(c);
        cycle();
      }
      call(2);
      (void)m.quick_stop();
      for (int i = 0; i < 100 && m.state() != ArmState::quick_stopped; ++i) cycle();
      call(1);
      (void)m.disable();
      for (int i = 0; i < 20; ++i) cycle();
      break;
    }
    case Story::remap_velocity:
      // disable() first: enable(other mode) straight from enabled leaves the axes in quick stop active
      // (their SYNC watchdog fires during the re-map) and the arm in `enabling` until disable()
      // (docs/fuzzing.md, findings).
      call(1);
      (void)m.disable();
      for (int i = 0; i < 20; ++i) cycle();
      call(12);  // enable(velocity): re-map RPDO1 through pre-operational
      (void)m.enable(ControlMode::velocity);
      for (int i = 0; i < 500 && m.state() != ArmState::enabled; ++i) cycle();
      for (int i = 0; i < 5; ++i) cycle();
      break;
    case Story::drive_fault:
      drives.inject_fault(3, 0x2310);
      for (int i = 0; i < 60 && !m.safe_state_reached(); ++i) cycle();
      call(1);
      (void)m.disable();
      for (int i = 0; i < 30; ++i) cycle();
      break;
  }
  fb.record = nullptr;
  fb.forward = nullptr;
  std::fprintf(stderr, "story %d fd %d: %zu bytes, phase %s, state %s, trip %s, axis 0 %s mode %d\n",
               static_cast<int>(story), fd ? 1 : 0, rec.size(), to_string(m.phase()), to_string(m.state()),
               to_string(m.trip_reason()), ds::to_string(m.axis(0).power), m.axis(0).mode_display);
  return rec;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <corpus dir>\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  write_seed(dir + "/seed-classic-boot-enable-move-quick-stop", record_story(false, Story::boot_enable_move_quick_stop));
  write_seed(dir + "/seed-fd-boot-enable-move-quick-stop", record_story(true, Story::boot_enable_move_quick_stop));
  write_seed(dir + "/seed-classic-remap-velocity", record_story(false, Story::remap_velocity));
  write_seed(dir + "/seed-classic-drive-fault", record_story(false, Story::drive_fault));
  return 0;
}
#endif
