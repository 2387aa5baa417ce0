// Fuzz target: CAN frames into the pure CANopen / CiA 402 codec (hal/include/retro/hal/linux/canopen.hpp,
// cia402.hpp, sdo_transfer.hpp, can_frame.hpp).
//
// Input: [PDO mapping: count, then 8 x (index u16, subindex, bits)] [SDO client setup: 4 bytes]
// [frame records (fuzz_frames.hpp)...]. Every frame goes through classify, every decoder, the error-frame
// decoder, the PDO unpacker with the fuzzed mapping, and an SDO client and server. Beyond "no crash"
// (ASan/UBSan) it checks:
//   * classify: node 1..127 and id == function code + node for node-addressed kinds, pdo_number 1..4
//     exactly for PDOs, error flag <=> kind error;
//   * decode -> encode -> decode is a fixpoint for NMT, SYNC, EMCY, heartbeat and SDO frames (and
//     encode reproduces the original payload where the encoding is unique);
//   * unpack_pdo -> pack_pdo reproduces the frame's data and length; sign-extended values are in range;
//   * statusword decoding is total and encode_statusword(decode(s)) decodes to the same state;
//     next_controlword never enables an axis the master does not want enabled, nor out of quick stop;
//   * the SDO state machines only ever emit well-formed 8-byte SDO frames of their own direction and
//     node, and report sizes within their buffers.
#include <array>
#include <cstddef>
#include <cstdint>

#include "fuzz_frames.hpp"
#include "fuzz_support.hpp"
#include "retro/hal/linux/canopen.hpp"
#include "retro/hal/linux/cia402.hpp"
#include "retro/hal/linux/sdo_transfer.hpp"

namespace {

using namespace retro::hal;
namespace co = retro::hal::canopen;
namespace ds = retro::hal::cia402;
using retro::fuzz::Reader;

bool node_kind(co::FrameKind k) {
  return k == co::FrameKind::emcy || k == co::FrameKind::tpdo || k == co::FrameKind::rpdo ||
         k == co::FrameKind::sdo_tx || k == co::FrameKind::sdo_rx || k == co::FrameKind::heartbeat;
}

void check_classify(const CanFrame& f) {
  const co::FrameClass c = co::classify(f);
  RETRO_FUZZ_CHECK(static_cast<int>(c.kind) <= static_cast<int>(co::FrameKind::error));
  RETRO_FUZZ_CHECK(((f.flags & can_flag::error) != 0) == (c.kind == co::FrameKind::error));
  if (node_kind(c.kind)) {
    RETRO_FUZZ_CHECK(co::valid_node(c.node));
    RETRO_FUZZ_CHECK((f.flags & (can_flag::extended | can_flag::rtr)) == 0);
    std::uint32_t base = 0;
    switch (c.kind) {
      case co::FrameKind::emcy: base = co::kCobEmcy; break;
      case co::FrameKind::tpdo: base = co::kCobTpdo[c.pdo_number - 1]; break;
      case co::FrameKind::rpdo: base = co::kCobRpdo[c.pdo_number - 1]; break;
      case co::FrameKind::sdo_tx: base = co::kCobSdoTx; break;
      case co::FrameKind::sdo_rx: base = co::kCobSdoRx; break;
      default: base = co::kCobHeartbeat; break;
    }
    RETRO_FUZZ_CHECK(f.id == base + c.node);
  } else {
    RETRO_FUZZ_CHECK(c.node == 0);
  }
  const bool pdo = c.kind == co::FrameKind::tpdo || c.kind == co::FrameKind::rpdo;
  RETRO_FUZZ_CHECK(pdo ? (c.pdo_number >= 1 && c.pdo_number <= 4) : c.pdo_number == 0);
  if (c.kind == co::FrameKind::nmt) RETRO_FUZZ_CHECK(f.id == co::kCobNmt);
  if (c.kind == co::FrameKind::sync) RETRO_FUZZ_CHECK(f.id == co::kCobSync);
  RETRO_FUZZ_CHECK(co::to_string(c.kind) != nullptr);
}

void check_frame_helpers(const CanFrame& f) {
  CanErrorInfo e{};
  const bool is_error = decode_error_frame(f, e);
  RETRO_FUZZ_CHECK(is_error == ((f.flags & can_flag::error) != 0));
  if (!is_error) RETRO_FUZZ_CHECK(!e.bus_off && !e.error_passive && e.tx_error_count == 0);
  if (is_well_formed(f) && !(f.flags & can_flag::error)) {
    RETRO_FUZZ_CHECK(f.len <= ((f.flags & can_flag::fd) ? kCanFdMaxData : kCanMaxData));
    RETRO_FUZZ_CHECK(f.id <= ((f.flags & can_flag::extended) ? 0x1FFFFFFFu : 0x7FFu));
  }
  const std::size_t r = fd_round_up_length(f.len);
  if (f.len <= kCanFdMaxData) RETRO_FUZZ_CHECK(r >= f.len && is_valid_fd_length(r));
}

void check_nmt_sync_emcy_heartbeat(const CanFrame& f) {
  co::NmtCommand cmd{};
  std::uint8_t node = 0;
  if (co::decode_nmt(f, cmd, node) == co::CodecStatus::ok) {
    CanFrame g{};
    RETRO_FUZZ_CHECK(co::encode_nmt(cmd, node, g) == co::CodecStatus::ok);
    RETRO_FUZZ_CHECK(g.id == f.id && g.len == 2 && g.data[0] == f.data[0] && g.data[1] == f.data[1]);
    RETRO_FUZZ_CHECK(co::to_string(cmd)[0] != 'u');  // a named command, not "unknown"
  }
  std::uint8_t counter = 0;
  if (co::decode_sync(f, counter) == co::CodecStatus::ok) {
    RETRO_FUZZ_CHECK(f.len <= 1);
    CanFrame g{};
    if (counter <= 240) {
      RETRO_FUZZ_CHECK(co::encode_sync(counter, g) == co::CodecStatus::ok);
      std::uint8_t again = 0xFF;
      RETRO_FUZZ_CHECK(co::decode_sync(g, again) == co::CodecStatus::ok && again == counter);
    } else {
      RETRO_FUZZ_CHECK(co::encode_sync(counter, g) == co::CodecStatus::invalid_argument);
    }
  }
  co::Emcy e{};
  if (co::decode_emcy(f, node, e) == co::CodecStatus::ok) {
    CanFrame g{};
    RETRO_FUZZ_CHECK(co::encode_emcy(node, e, g) == co::CodecStatus::ok);
    RETRO_FUZZ_CHECK(g.id == f.id && g.len == 8);
    for (std::size_t i = 0; i < 8; ++i) RETRO_FUZZ_CHECK(g.data[i] == f.data[i]);
  }
  co::NmtState st{};
  if (co::decode_heartbeat(f, node, st) == co::CodecStatus::ok) {
    RETRO_FUZZ_CHECK(co::valid_nmt_state(static_cast<std::uint8_t>(st)));
    CanFrame g{};
    RETRO_FUZZ_CHECK(co::encode_heartbeat(node, st, g) == co::CodecStatus::ok);
    RETRO_FUZZ_CHECK(g.id == f.id && g.len == 1 && g.data[0] == (f.data[0] & 0x7F));
  }
}

// The fields an SDO frame's encoding determines (data bytes only as far as they carry data).
bool same_sdo(const co::SdoFrame& a, const co::SdoFrame& b) {
  if (a.request != b.request || a.command != b.command) return false;
  switch (a.command) {
    case co::SdoCommand::abort:
      return a.index == b.index && a.subindex == b.subindex && a.abort_code == b.abort_code;
    case co::SdoCommand::download_initiate:
    case co::SdoCommand::upload_initiate: {
      if (a.index != b.index || a.subindex != b.subindex) return false;
      const bool carries = (a.command == co::SdoCommand::download_initiate) == a.request;
      if (!carries) return true;
      if (a.expedited != b.expedited) return false;
      if (a.expedited) {
        if (a.data_len != b.data_len) return false;
        for (std::size_t i = 0; i < a.data_len; ++i)
          if (a.data[i] != b.data[i]) return false;
        return true;
      }
      return a.size_indicated == b.size_indicated && (!a.size_indicated || a.size == b.size);
    }
    case co::SdoCommand::download_segment:
    case co::SdoCommand::upload_segment: {
      if (a.toggle != b.toggle) return false;
      const bool carries = (a.command == co::SdoCommand::download_segment) == a.request;
      if (!carries) return true;
      if (a.last != b.last || a.data_len != b.data_len) return false;
      for (std::size_t i = 0; i < a.data_len; ++i)
        if (a.data[i] != b.data[i]) return false;
      return true;
    }
    case co::SdoCommand::block: return false;
  }
  return false;
}

void check_sdo(const CanFrame& f) {
  std::uint8_t node = 0;
  co::SdoFrame s{};
  const co::CodecStatus st = co::decode_sdo(f, node, s);
  RETRO_FUZZ_CHECK(static_cast<int>(st) <= static_cast<int>(co::CodecStatus::unsupported));
  if (st != co::CodecStatus::ok) return;
  RETRO_FUZZ_CHECK(co::valid_node(node) && f.len == 8);
  RETRO_FUZZ_CHECK(s.command != co::SdoCommand::block);
  RETRO_FUZZ_CHECK(s.data_len <= (s.expedited ? 4 : 7));
  CanFrame g{};
  RETRO_FUZZ_CHECK(co::encode_sdo(node, s, g) == co::CodecStatus::ok);
  RETRO_FUZZ_CHECK(g.id == f.id && g.len == 8);
  std::uint8_t node2 = 0;
  co::SdoFrame s2{};
  RETRO_FUZZ_CHECK(co::decode_sdo(g, node2, s2) == co::CodecStatus::ok);
  RETRO_FUZZ_CHECK(node2 == node && same_sdo(s, s2));
}

void check_pdo(const co::PdoMapping& m, const CanFrame& f) {
  std::uint64_t raw[co::kPdoMaxEntries] = {};
  const co::CodecStatus st = co::unpack_pdo(m, f, raw);
  if (!m.valid(kCanFdMaxData)) {
    RETRO_FUZZ_CHECK(st == co::CodecStatus::invalid_argument);
    return;
  }
  if (st != co::CodecStatus::ok) {
    RETRO_FUZZ_CHECK(st == co::CodecStatus::wrong_length);
    return;
  }
  const bool fd = (f.flags & can_flag::fd) != 0;
  const std::size_t n = m.bytes();
  RETRO_FUZZ_CHECK(fd ? f.len == fd_round_up_length(n) : (f.len == n && n <= kCanMaxData));
  std::int64_t values[co::kPdoMaxEntries] = {};
  std::int64_t signed_values[co::kPdoMaxEntries] = {};
  for (std::size_t i = 0; i < m.count; ++i) {
    const std::uint8_t bits = m.entries[i].bits;
    RETRO_FUZZ_CHECK(bits == 64 || raw[i] < (std::uint64_t{1} << bits));
    values[i] = static_cast<std::int64_t>(raw[i]);
    signed_values[i] = co::sign_extend(raw[i], bits);
    RETRO_FUZZ_CHECK(signed_values[i] >= -(std::int64_t{1} << (bits - 1)) &&
                     signed_values[i] < (std::int64_t{1} << (bits - 1)));
  }
  if (f.id > 0x7FFu) return;  // pack_pdo builds standard frames only
  for (const std::int64_t* v : {values, signed_values}) {
    CanFrame g{};
    RETRO_FUZZ_CHECK(co::pack_pdo(m, f.id, v, fd, g) == co::CodecStatus::ok);
    RETRO_FUZZ_CHECK(g.id == f.id && g.len == f.len);
    for (std::size_t i = 0; i < n; ++i) RETRO_FUZZ_CHECK(g.data[i] == f.data[i]);
    std::uint64_t back[co::kPdoMaxEntries] = {};
    RETRO_FUZZ_CHECK(co::unpack_pdo(m, g, back) == co::CodecStatus::ok);
    for (std::size_t i = 0; i < m.count; ++i) RETRO_FUZZ_CHECK(back[i] == raw[i]);
  }
}

void check_cia402(const CanFrame& f) {
  const std::uint16_t word = co::get_u16(&f.data[0]);
  const ds::PowerState p = ds::decode_statusword(word);
  RETRO_FUZZ_CHECK(static_cast<int>(p) <= static_cast<int>(ds::PowerState::fault));
  RETRO_FUZZ_CHECK(ds::decode_statusword(ds::encode_statusword(p)) == p);
  const ds::Command c = ds::decode_controlword(co::get_u16(&f.data[2]));
  RETRO_FUZZ_CHECK(static_cast<int>(c) <= static_cast<int>(ds::Command::disable_operation));
  for (int t = 0; t < 3; ++t) {
    const auto target = static_cast<ds::Target>(t);
    bool phase = (f.data[4] & 1u) != 0;
    const std::uint16_t cw = ds::next_controlword(p, target, phase);
    const ds::Command cmd = ds::decode_controlword(cw);
    if (target != ds::Target::operation_enabled)
      RETRO_FUZZ_CHECK(cmd != ds::Command::enable_operation && cmd != ds::Command::switch_on &&
                       cmd != ds::Command::shutdown);
    if (p == ds::PowerState::quick_stop_active) RETRO_FUZZ_CHECK(cmd != ds::Command::enable_operation);
    // What the drive does with it never powers up from a state the master did not ask to leave.
    const ds::PowerState next = ds::drive_transition(p, cw, co::get_u16(&f.data[2]), false);
    RETRO_FUZZ_CHECK(static_cast<int>(next) <= static_cast<int>(ds::PowerState::fault));
    if (target != ds::Target::operation_enabled && p != ds::PowerState::operation_enabled)
      RETRO_FUZZ_CHECK(next != ds::PowerState::operation_enabled);
  }
  const ds::PowerState faulted = ds::drive_transition(p, co::get_u16(&f.data[2]), co::get_u16(&f.data[4]), true);
  if (p != ds::PowerState::fault && p != ds::PowerState::fault_reaction_active)
    RETRO_FUZZ_CHECK(faulted == ds::PowerState::fault_reaction_active);
}

// A tiny object dictionary for the server: 0x2000 sub 0..3 hold up to 64 bytes each; 0x2001 is read-only.
class FuzzDictionary final : public co::ObjectDictionary {
 public:
  std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t capacity,
                     std::size_t& size) noexcept override {
    if (index != 0x2000 && index != 0x2001) return co::sdo_abort::no_object;
    if (sub > 3) return co::sdo_abort::no_subindex;
    const Value& v = values_[sub];
    if (v.size > capacity) return co::sdo_abort::out_of_memory;
    for (std::size_t i = 0; i < v.size; ++i) out[i] = v.bytes[i];
    size = v.size;
    return 0;
  }
  std::uint32_t write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* in, std::size_t size) noexcept override {
    if (index == 0x2001) return co::sdo_abort::read_only;
    if (index != 0x2000) return co::sdo_abort::no_object;
    if (sub > 3) return co::sdo_abort::no_subindex;
    RETRO_FUZZ_CHECK(size <= co::kSdoMaxBytes);
    Value& v = values_[sub];
    for (std::size_t i = 0; i < size; ++i) v.bytes[i] = in[i];
    v.size = size;
    return 0;
  }

 private:
  struct Value {
    std::array<std::uint8_t, co::kSdoMaxBytes> bytes{};
    std::size_t size = 0;
  };
  std::array<Value, 4> values_{{{{'r', 'e', 't', 'r', 'o'}, 5}, {{1, 2}, 2}, {{}, 0}, {{}, 64}}};
};

void check_sdo_out(const CanFrame& out, bool request, std::uint8_t node) {
  RETRO_FUZZ_CHECK(is_well_formed(out) && out.len == 8);
  RETRO_FUZZ_CHECK(out.id == (request ? co::kCobSdoRx : co::kCobSdoTx) + node);
  std::uint8_t n = 0;
  co::SdoFrame s{};
  RETRO_FUZZ_CHECK(co::decode_sdo(out, n, s) == co::CodecStatus::ok && s.request == request && n == node);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  co::PdoMapping map{};
  map.count = static_cast<std::uint8_t>(in.u8() % 10);  // 9 = one more than a mapping may hold
  for (auto& e : map.entries) {
    e.index = in.u16();
    e.subindex = in.u8();
    const std::uint8_t b = in.u8();
    e.bits = (b & 0x80u) ? b : static_cast<std::uint8_t>(8u << (b % 3));  // mostly 8/16/32, sometimes raw
  }
  const std::uint8_t setup = in.u8();
  const auto node = static_cast<std::uint8_t>(1 + in.u8() % co::kMaxNodeId);
  const std::uint8_t download_len = in.u8();
  const std::uint8_t server_node = static_cast<std::uint8_t>(1 + in.u8() % co::kMaxNodeId);

  co::SdoClient client;
  CanFrame out{};
  constexpr Nanoseconds kTimeout = 50'000'000;
  Nanoseconds now = 1'000'000;
  std::uint8_t payload[co::kSdoMaxBytes + 8];
  for (std::size_t i = 0; i < sizeof payload; ++i) payload[i] = static_cast<std::uint8_t>(i * 7 + 1);
  const bool download = (setup & 1u) != 0;
  const bool started = download ? client.start_download(node, 0x2000, setup >> 4, payload, download_len, now, kTimeout, out)
                                 : client.start_upload(node, 0x2000, setup >> 4, now, kTimeout, out);
  RETRO_FUZZ_CHECK(started == (!download || (download_len >= 1 && download_len <= co::kSdoMaxBytes)));
  if (started) check_sdo_out(out, true, node);
  co::SdoServer server;
  FuzzDictionary od;

  while (!in.empty()) {
    const CanFrame f = retro::fuzz::read_frame(in);
    check_classify(f);
    check_frame_helpers(f);
    check_nmt_sync_emcy_heartbeat(f);
    check_sdo(f);
    check_pdo(map, f);
    check_cia402(f);

    now += 1'000'000;
    if (client.on_frame(f, now, out)) check_sdo_out(out, true, node);
    const co::SdoResult r = client.result();
    RETRO_FUZZ_CHECK(static_cast<int>(r) <= static_cast<int>(co::SdoResult::timed_out));
    RETRO_FUZZ_CHECK(client.size() <= co::kSdoMaxBytes);
    if (r == co::SdoResult::timed_out) RETRO_FUZZ_CHECK(client.abort_code() == co::sdo_abort::timeout);
    if ((f.flags & can_flag::rtr) && client.poll(now + kTimeout, out)) {  // RTR flag: let time run out
      check_sdo_out(out, true, node);
      RETRO_FUZZ_CHECK(client.result() == co::SdoResult::timed_out);
    }
    if (server.on_frame(server_node, f, od, out)) check_sdo_out(out, false, server_node);
  }
  return 0;
}
