#pragma once
// CANopen (CiA 301) frame codec: NMT, SYNC, EMCY, heartbeat, SDO frames and PDO packing by a mapping
// table. Pure functions on CanFrame: no allocation, no system calls, no exceptions.
//
// Pre-defined connection set (CiA 301 §7.3.5): COB-ID = function code + node id (1..127).
//   NMT 0x000, SYNC 0x080, EMCY 0x080+n, TPDO1..4 0x180/0x280/0x380/0x480+n, RPDO1..4
//   0x200/0x300/0x400/0x500+n, SDO server->client 0x580+n, SDO client->server 0x600+n, heartbeat 0x700+n.
// All multi-byte values are little-endian.
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/hal/linux/can_frame.hpp"

namespace retro::hal::canopen {

enum class CodecStatus : std::uint8_t {
  ok = 0,
  wrong_id,          // the frame's COB-ID is not of the decoded kind (or flags: extended/RTR/error)
  wrong_length,      // the frame's data length does not match the kind or the PDO mapping
  invalid_argument,  // node id outside 1..127 (0 allowed for NMT broadcast), bad enum value, oversize
  unsupported,       // a well-formed frame using a protocol feature this codec does not handle
};
[[nodiscard]] constexpr const char* to_string(CodecStatus s) noexcept {
  switch (s) {
    case CodecStatus::ok: return "ok";
    case CodecStatus::wrong_id: return "wrong_id";
    case CodecStatus::wrong_length: return "wrong_length";
    case CodecStatus::invalid_argument: return "invalid_argument";
    case CodecStatus::unsupported: return "unsupported";
  }
  return "unknown";
}

inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcy = 0x080;
inline constexpr std::uint32_t kCobTpdo[4] = {0x180, 0x280, 0x380, 0x480};
inline constexpr std::uint32_t kCobRpdo[4] = {0x200, 0x300, 0x400, 0x500};
inline constexpr std::uint32_t kCobSdoTx = 0x580;  // server (drive) -> client (master)
inline constexpr std::uint32_t kCobSdoRx = 0x600;  // client (master) -> server (drive)
inline constexpr std::uint32_t kCobHeartbeat = 0x700;
inline constexpr std::uint8_t kMaxNodeId = 127;

[[nodiscard]] constexpr bool valid_node(std::uint8_t node) noexcept { return node >= 1 && node <= kMaxNodeId; }

// ---- classification -------------------------------------------------------------------------
enum class FrameKind : std::uint8_t { unknown = 0, nmt, sync, emcy, tpdo, rpdo, sdo_tx, sdo_rx, heartbeat, error };
[[nodiscard]] constexpr const char* to_string(FrameKind k) noexcept {
  switch (k) {
    case FrameKind::unknown: return "unknown";
    case FrameKind::nmt: return "NMT";
    case FrameKind::sync: return "SYNC";
    case FrameKind::emcy: return "EMCY";
    case FrameKind::tpdo: return "TPDO";
    case FrameKind::rpdo: return "RPDO";
    case FrameKind::sdo_tx: return "SDO-tx";
    case FrameKind::sdo_rx: return "SDO-rx";
    case FrameKind::heartbeat: return "HEARTBEAT";
    case FrameKind::error: return "ERROR";
  }
  return "unknown";
}
struct FrameClass {
  FrameKind kind = FrameKind::unknown;
  std::uint8_t node = 0;        // 1..127 for node-addressed kinds, 0 otherwise
  std::uint8_t pdo_number = 0;  // 1..4 for PDOs
};
// Classifies by COB-ID alone (extended frames and RTR are `unknown` in the pre-defined set, and so is
// an identifier above 0x7FF on a base frame: it is no COB-ID, and its low 11 bits must not alias one).
[[nodiscard]] constexpr FrameClass classify(const CanFrame& f) noexcept {
  FrameClass c{};
  if (f.flags & can_flag::error) {
    c.kind = FrameKind::error;
    return c;
  }
  if (f.flags & (can_flag::extended | can_flag::rtr)) return c;
  if (f.id > 0x7FFu) return c;
  const std::uint32_t fc = f.id & 0x780u;
  const auto node = static_cast<std::uint8_t>(f.id & 0x7Fu);
  if (f.id == kCobNmt) {
    c.kind = FrameKind::nmt;
    return c;
  }
  if (f.id == kCobSync) {
    c.kind = FrameKind::sync;
    return c;
  }
  if (node == 0) return c;
  c.node = node;
  switch (fc) {
    case 0x080: c.kind = FrameKind::emcy; break;
    case 0x180: case 0x280: case 0x380: case 0x480:
      c.kind = FrameKind::tpdo;
      c.pdo_number = static_cast<std::uint8_t>(((fc - 0x180u) >> 8) + 1u);
      break;
    case 0x200: case 0x300: case 0x400: case 0x500:
      c.kind = FrameKind::rpdo;
      c.pdo_number = static_cast<std::uint8_t>(((fc - 0x200u) >> 8) + 1u);
      break;
    case 0x580: c.kind = FrameKind::sdo_tx; break;
    case 0x600: c.kind = FrameKind::sdo_rx; break;
    case 0x700: c.kind = FrameKind::heartbeat; break;
    default: c.node = 0; break;
  }
  return c;
}

// ---- little-endian helpers ------------------------------------------------------------------
[[nodiscard]] constexpr std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
[[nodiscard]] constexpr std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
constexpr void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFFu);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
constexpr void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
constexpr void clear(CanFrame& f) noexcept { f = CanFrame{}; }

// ---- NMT ------------------------------------------------------------------------------------
enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  enter_pre_operational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82,
};
[[nodiscard]] constexpr bool valid_nmt_command(std::uint8_t c) noexcept {
  return c == 0x01 || c == 0x02 || c == 0x80 || c == 0x81 || c == 0x82;
}
[[nodiscard]] constexpr const char* to_string(NmtCommand c) noexcept {
  switch (c) {
    case NmtCommand::start: return "start";
    case NmtCommand::stop: return "stop";
    case NmtCommand::enter_pre_operational: return "enter_pre_operational";
    case NmtCommand::reset_node: return "reset_node";
    case NmtCommand::reset_communication: return "reset_communication";
  }
  return "unknown";
}
// node 0 addresses all nodes. Fails: invalid_argument (node > 127 or unknown command; f cleared).
constexpr CodecStatus encode_nmt(NmtCommand cmd, std::uint8_t node, CanFrame& f) noexcept {
  clear(f);
  if (node > kMaxNodeId || !valid_nmt_command(static_cast<std::uint8_t>(cmd))) return CodecStatus::invalid_argument;
  f.id = kCobNmt;
  f.len = 2;
  f.data[0] = static_cast<std::uint8_t>(cmd);
  f.data[1] = node;
  return CodecStatus::ok;
}
// Fails: wrong_id, wrong_length (!= 2), invalid_argument (unknown command or node > 127). Outputs untouched.
constexpr CodecStatus decode_nmt(const CanFrame& f, NmtCommand& cmd, std::uint8_t& node) noexcept {
  if (classify(f).kind != FrameKind::nmt) return CodecStatus::wrong_id;
  if (f.len != 2) return CodecStatus::wrong_length;
  if (!valid_nmt_command(f.data[0]) || f.data[1] > kMaxNodeId) return CodecStatus::invalid_argument;
  cmd = static_cast<NmtCommand>(f.data[0]);
  node = f.data[1];
  return CodecStatus::ok;
}

// ---- SYNC -----------------------------------------------------------------------------------
// counter 0: SYNC without counter (0 bytes); 1..240: one-byte counter (CiA 301 object 0x1019).
constexpr CodecStatus encode_sync(std::uint8_t counter, CanFrame& f) noexcept {
  clear(f);
  if (counter > 240) return CodecStatus::invalid_argument;
  f.id = kCobSync;
  f.len = counter == 0 ? 0 : 1;
  f.data[0] = counter;
  return CodecStatus::ok;
}
constexpr CodecStatus decode_sync(const CanFrame& f, std::uint8_t& counter) noexcept {
  if (classify(f).kind != FrameKind::sync) return CodecStatus::wrong_id;
  if (f.len > 1) return CodecStatus::wrong_length;
  counter = f.len == 1 ? f.data[0] : 0;
  return CodecStatus::ok;
}

// ---- EMCY -----------------------------------------------------------------------------------
struct Emcy {
  std::uint16_t code = 0;            // CiA 301 emergency error code (0x0000 = error reset / no error)
  std::uint8_t error_register = 0;   // object 0x1001
  std::array<std::uint8_t, 5> vendor{};
};
constexpr CodecStatus encode_emcy(std::uint8_t node, const Emcy& e, CanFrame& f) noexcept {
  clear(f);
  if (!valid_node(node)) return CodecStatus::invalid_argument;
  f.id = kCobEmcy + node;
  f.len = 8;
  put_u16(&f.data[0], e.code);
  f.data[2] = e.error_register;
  for (std::size_t i = 0; i < 5; ++i) f.data[3 + i] = e.vendor[i];
  return CodecStatus::ok;
}
constexpr CodecStatus decode_emcy(const CanFrame& f, std::uint8_t& node, Emcy& e) noexcept {
  const FrameClass c = classify(f);
  if (c.kind != FrameKind::emcy) return CodecStatus::wrong_id;
  if (f.len != 8) return CodecStatus::wrong_length;
  node = c.node;
  e.code = get_u16(&f.data[0]);
  e.error_register = f.data[2];
  for (std::size_t i = 0; i < 5; ++i) e.vendor[i] = f.data[3 + i];
  return CodecStatus::ok;
}

// ---- heartbeat ------------------------------------------------------------------------------
enum class NmtState : std::uint8_t { boot_up = 0x00, stopped = 0x04, operational = 0x05, pre_operational = 0x7F };
[[nodiscard]] constexpr bool valid_nmt_state(std::uint8_t s) noexcept {
  return s == 0x00 || s == 0x04 || s == 0x05 || s == 0x7F;
}
[[nodiscard]] constexpr const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::boot_up: return "boot_up";
    case NmtState::stopped: return "stopped";
    case NmtState::operational: return "operational";
    case NmtState::pre_operational: return "pre_operational";
  }
  return "unknown";
}
constexpr CodecStatus encode_heartbeat(std::uint8_t node, NmtState s, CanFrame& f) noexcept {
  clear(f);
  if (!valid_node(node) || !valid_nmt_state(static_cast<std::uint8_t>(s))) return CodecStatus::invalid_argument;
  f.id = kCobHeartbeat + node;
  f.len = 1;
  f.data[0] = static_cast<std::uint8_t>(s);
  return CodecStatus::ok;
}
// The toggle bit (bit 7, node guarding only) is ignored.
constexpr CodecStatus decode_heartbeat(const CanFrame& f, std::uint8_t& node, NmtState& s) noexcept {
  const FrameClass c = classify(f);
  if (c.kind != FrameKind::heartbeat) return CodecStatus::wrong_id;
  if (f.len != 1) return CodecStatus::wrong_length;
  const auto v = static_cast<std::uint8_t>(f.data[0] & 0x7Fu);
  if (!valid_nmt_state(v)) return CodecStatus::invalid_argument;
  node = c.node;
  s = static_cast<NmtState>(v);
  return CodecStatus::ok;
}

// ---- SDO frames (CiA 301 §7.2.4.3) ----------------------------------------------------------
// One SDO frame, decoded. Direction is given by the COB-ID (sdo_rx: client request, sdo_tx: server answer).
enum class SdoCommand : std::uint8_t {
  download_initiate = 0,  // request: ccs 1; answer: scs 3
  download_segment,       // request: ccs 0; answer: scs 1
  upload_initiate,        // request: ccs 2; answer: scs 2
  upload_segment,         // request: ccs 3; answer: scs 0
  abort,                  // either direction: cs 4
  block,                  // ccs/scs 5 or 6 (block transfer; not supported by this codec)
};
[[nodiscard]] constexpr const char* to_string(SdoCommand c) noexcept {
  switch (c) {
    case SdoCommand::download_initiate: return "download-initiate";
    case SdoCommand::download_segment: return "download-segment";
    case SdoCommand::upload_initiate: return "upload-initiate";
    case SdoCommand::upload_segment: return "upload-segment";
    case SdoCommand::abort: return "abort";
    case SdoCommand::block: return "block";
  }
  return "unknown";
}
struct SdoFrame {
  bool request = true;  // true: client->server (0x600+n); false: server->client (0x580+n)
  SdoCommand command = SdoCommand::abort;
  std::uint16_t index = 0;    // initiate and abort only
  std::uint8_t subindex = 0;  // initiate and abort only
  bool expedited = false;     // initiate: data in bytes 4..7
  bool size_indicated = false;
  std::uint32_t size = 0;     // initiate, size_indicated && !expedited: total bytes of the transfer
  bool toggle = false;        // segments
  bool last = false;          // segments: c bit, no more segments
  std::uint8_t data_len = 0;  // bytes in data: expedited 1..4 (4 if no size indicated), segment 0..7
  std::array<std::uint8_t, 7> data{};
  std::uint32_t abort_code = 0;
};

namespace sdo_abort {
inline constexpr std::uint32_t toggle_bit = 0x05030000;
inline constexpr std::uint32_t timeout = 0x05040000;
inline constexpr std::uint32_t invalid_command = 0x05040001;
inline constexpr std::uint32_t out_of_memory = 0x05040005;
inline constexpr std::uint32_t unsupported_access = 0x06010000;
inline constexpr std::uint32_t write_only = 0x06010001;
inline constexpr std::uint32_t read_only = 0x06010002;
inline constexpr std::uint32_t no_object = 0x06020000;
inline constexpr std::uint32_t cannot_map = 0x06040041;
inline constexpr std::uint32_t pdo_too_long = 0x06040042;
inline constexpr std::uint32_t length_mismatch = 0x06070010;
inline constexpr std::uint32_t length_too_high = 0x06070012;
inline constexpr std::uint32_t length_too_low = 0x06070013;
inline constexpr std::uint32_t no_subindex = 0x06090011;
inline constexpr std::uint32_t value_range = 0x06090030;
inline constexpr std::uint32_t general = 0x08000000;
inline constexpr std::uint32_t device_state = 0x08000022;
}  // namespace sdo_abort

// Encodes `s` into an SDO frame for `node` (8 bytes, unused bytes zero). Fails: invalid_argument
// (node, data_len out of range for the command, block command).
constexpr CodecStatus encode_sdo(std::uint8_t node, const SdoFrame& s, CanFrame& f) noexcept {
  clear(f);
  if (!valid_node(node)) return CodecStatus::invalid_argument;
  f.id = (s.request ? kCobSdoRx : kCobSdoTx) + node;
  f.len = 8;
  std::uint8_t& cs = f.data[0];
  auto put_mux = [&f, &s]() {
    put_u16(&f.data[1], s.index);
    f.data[3] = s.subindex;
  };
  switch (s.command) {
    case SdoCommand::download_initiate:
    case SdoCommand::upload_initiate: {
      const bool carries_data = (s.command == SdoCommand::download_initiate) == s.request;
      const std::uint8_t ccs = s.command == SdoCommand::download_initiate ? (s.request ? 1 : 3) : 2;
      cs = static_cast<std::uint8_t>(ccs << 5);
      put_mux();
      if (!carries_data) return CodecStatus::ok;  // download answer / upload request: mux only
      if (s.expedited) {
        if (s.data_len < 1 || s.data_len > 4) return CodecStatus::invalid_argument;
        cs = static_cast<std::uint8_t>(cs | ((4 - s.data_len) << 2) | 0x03);
        for (std::size_t i = 0; i < s.data_len; ++i) f.data[4 + i] = s.data[i];
      } else {
        cs = static_cast<std::uint8_t>(cs | (s.size_indicated ? 0x01 : 0x00));
        if (s.size_indicated) put_u32(&f.data[4], s.size);
      }
      return CodecStatus::ok;
    }
    case SdoCommand::download_segment:
    case SdoCommand::upload_segment: {
      const bool carries_data = (s.command == SdoCommand::download_segment) == s.request;
      const std::uint8_t ccs = s.command == SdoCommand::download_segment ? (s.request ? 0 : 1) : (s.request ? 3 : 0);
      cs = static_cast<std::uint8_t>((ccs << 5) | (s.toggle ? 0x10 : 0x00));
      if (!carries_data) return CodecStatus::ok;
      if (s.data_len > 7) return CodecStatus::invalid_argument;
      cs = static_cast<std::uint8_t>(cs | ((7 - s.data_len) << 1) | (s.last ? 0x01 : 0x00));
      for (std::size_t i = 0; i < s.data_len; ++i) f.data[1 + i] = s.data[i];
      return CodecStatus::ok;
    }
    case SdoCommand::abort:
      cs = 0x80;
      put_mux();
      put_u32(&f.data[4], s.abort_code);
      return CodecStatus::ok;
    case SdoCommand::block: break;
  }
  clear(f);
  return CodecStatus::invalid_argument;
}

// Decodes an SDO frame of either direction. Fails: wrong_id, wrong_length (!= 8), unsupported (block
// transfer or reserved command specifier), invalid_argument (expedited with n inconsistent).
constexpr CodecStatus decode_sdo(const CanFrame& f, std::uint8_t& node, SdoFrame& s) noexcept {
  const FrameClass c = classify(f);
  if (c.kind != FrameKind::sdo_rx && c.kind != FrameKind::sdo_tx) return CodecStatus::wrong_id;
  if (f.len != 8) return CodecStatus::wrong_length;
  SdoFrame o{};
  o.request = c.kind == FrameKind::sdo_rx;
  const std::uint8_t cs = f.data[0];
  const auto spec = static_cast<std::uint8_t>(cs >> 5);
  auto get_mux = [&f, &o]() {
    o.index = get_u16(&f.data[1]);
    o.subindex = f.data[3];
  };
  auto initiate_data = [&f, &o, cs]() {
    o.expedited = (cs & 0x02) != 0;
    o.size_indicated = (cs & 0x01) != 0;
    if (o.expedited) {
      o.data_len = o.size_indicated ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : 4;
      for (std::size_t i = 0; i < 4; ++i) o.data[i] = f.data[4 + i];
    } else if (o.size_indicated) {
      o.size = get_u32(&f.data[4]);
    }
  };
  auto segment_data = [&f, &o, cs]() {
    o.toggle = (cs & 0x10) != 0;
    o.last = (cs & 0x01) != 0;
    o.data_len = static_cast<std::uint8_t>(7 - ((cs >> 1) & 0x07));
    for (std::size_t i = 0; i < 7; ++i) o.data[i] = f.data[1 + i];
  };
  if (spec == 4) {
    o.command = SdoCommand::abort;
    get_mux();
    o.abort_code = get_u32(&f.data[4]);
  } else if (spec == 5 || spec == 6) {
    return CodecStatus::unsupported;
  } else if (o.request) {
    switch (spec) {
      case 0: o.command = SdoCommand::download_segment; segment_data(); break;
      case 1: o.command = SdoCommand::download_initiate; get_mux(); initiate_data(); break;
      case 2: o.command = SdoCommand::upload_initiate; get_mux(); break;
      case 3: o.command = SdoCommand::upload_segment; o.toggle = (cs & 0x10) != 0; break;
      default: return CodecStatus::unsupported;
    }
  } else {
    switch (spec) {
      case 0: o.command = SdoCommand::upload_segment; segment_data(); break;
      case 1: o.command = SdoCommand::download_segment; o.toggle = (cs & 0x10) != 0; break;
      case 2: o.command = SdoCommand::upload_initiate; get_mux(); initiate_data(); break;
      case 3: o.command = SdoCommand::download_initiate; get_mux(); break;
      default: return CodecStatus::unsupported;
    }
  }
  node = c.node;
  s = o;
  return CodecStatus::ok;
}

// ---- PDO mapping ----------------------------------------------------------------------------
// A mapping entry as stored in 0x1600+k / 0x1A00+k sub 1..8: index << 16 | subindex << 8 | bit length.
struct PdoEntry {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint8_t bits = 0;  // 8, 16 or 32 (byte-aligned mappings only)
};
[[nodiscard]] constexpr std::uint32_t mapping_word(const PdoEntry& e) noexcept {
  return (static_cast<std::uint32_t>(e.index) << 16) | (static_cast<std::uint32_t>(e.subindex) << 8) | e.bits;
}
[[nodiscard]] constexpr PdoEntry from_mapping_word(std::uint32_t w) noexcept {
  return PdoEntry{static_cast<std::uint16_t>(w >> 16), static_cast<std::uint8_t>((w >> 8) & 0xFFu),
                  static_cast<std::uint8_t>(w & 0xFFu)};
}

inline constexpr std::size_t kPdoMaxEntries = 8;
struct PdoMapping {
  std::array<PdoEntry, kPdoMaxEntries> entries{};
  std::uint8_t count = 0;
  // Total bytes; 0 when an entry has a bit length other than 8/16/32 (see valid()).
  [[nodiscard]] constexpr std::size_t bytes() const noexcept {
    std::size_t n = 0;
    for (std::size_t i = 0; i < count && i < kPdoMaxEntries; ++i) n += entries[i].bits / 8u;
    return n;
  }
  [[nodiscard]] constexpr bool valid(std::size_t max_bytes = kCanMaxData) const noexcept {
    if (count > kPdoMaxEntries) return false;
    for (std::size_t i = 0; i < count; ++i) {
      const std::uint8_t b = entries[i].bits;
      if (b != 8 && b != 16 && b != 32) return false;
    }
    return bytes() <= max_bytes;
  }
};

// Sign-extends the low `bits` of `raw`.
[[nodiscard]] constexpr std::int64_t sign_extend(std::uint64_t raw, std::uint8_t bits) noexcept {
  if (bits == 0 || bits >= 64) return static_cast<std::int64_t>(raw);
  const std::uint64_t m = 1ull << (bits - 1);
  const std::uint64_t v = raw & ((1ull << bits) - 1ull);
  return static_cast<std::int64_t>(v ^ m) - static_cast<std::int64_t>(m);
}

// Packs values[0..count) (raw, low bits taken, two's complement for signed objects) into f.data in
// mapping order, sets f.id = cob_id and f.len = mapping bytes (rounded up to a valid FD length when
// `fd`). Fails: invalid_argument (mapping invalid for the frame type or a value does not fit its bit
// length as signed or unsigned); f cleared.
constexpr CodecStatus pack_pdo(const PdoMapping& m, std::uint32_t cob_id, const std::int64_t* values, bool fd,
                               CanFrame& f) noexcept {
  clear(f);
  if (!m.valid(fd ? kCanFdMaxData : kCanMaxData) || cob_id > 0x7FFu) return CodecStatus::invalid_argument;
  std::size_t pos = 0;
  for (std::size_t i = 0; i < m.count; ++i) {
    const std::uint8_t bits = m.entries[i].bits;
    const std::int64_t v = values[i];
    const std::int64_t lo = -(std::int64_t{1} << (bits - 1));
    const std::int64_t hi = (std::int64_t{1} << bits) - 1;  // accept signed or unsigned range
    if (v < lo || v > hi) {
      clear(f);
      return CodecStatus::invalid_argument;
    }
    const auto u = static_cast<std::uint64_t>(v);
    for (std::size_t b = 0; b < bits / 8u; ++b) f.data[pos++] = static_cast<std::uint8_t>((u >> (8 * b)) & 0xFFu);
  }
  f.id = cob_id;
  f.len = static_cast<std::uint8_t>(fd ? fd_round_up_length(pos) : pos);
  if (fd) f.flags = can_flag::fd;
  return CodecStatus::ok;
}

// Unpacks f.data into raw_out[0..count) (unsigned, zero-extended; use sign_extend for signed objects).
// Fails: wrong_length when f.len differs from the mapping's bytes (for FD: its rounded length),
// invalid_argument for an invalid mapping. raw_out untouched on failure.
constexpr CodecStatus unpack_pdo(const PdoMapping& m, const CanFrame& f, std::uint64_t* raw_out) noexcept {
  if (!m.valid(kCanFdMaxData)) return CodecStatus::invalid_argument;
  const std::size_t n = m.bytes();
  const bool fd = (f.flags & can_flag::fd) != 0;
  if (f.len != (fd ? fd_round_up_length(n) : n) || (!fd && n > kCanMaxData)) return CodecStatus::wrong_length;
  std::size_t pos = 0;
  for (std::size_t i = 0; i < m.count; ++i) {
    std::uint64_t u = 0;
    const std::size_t nb = m.entries[i].bits / 8u;
    for (std::size_t b = 0; b < nb; ++b) u |= static_cast<std::uint64_t>(f.data[pos + b]) << (8 * b);
    pos += nb;
    raw_out[i] = u;
  }
  return CodecStatus::ok;
}

}  // namespace retro::hal::canopen
