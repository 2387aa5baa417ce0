// `retro candump`: decode CANopen / CiA 402 traffic into readable lines (or JSON lines) from a
// can-utils `candump -L` log, or live from a SocketCAN interface.
//
//   retro candump vcan0.log                  decode a log ("-" = stdin)
//   retro candump --interface vcan0 -n 100   decode 100 live frames
//   retro candump log --config pdo.yaml      PDO mapping other than the master's default
//
// Config (YAML, all keys optional; mapping words as in 0x1600/0x1A00: index<<16 | sub<<8 | bits):
//   nodes: [1, 2, 3, 4, 5, 6, 7]
//   rpdo1: [0x60400010, 0x60600008, 0x607A0020]
//   tpdo1: [0x60410010, 0x60610008, 0x60640020]
//   tpdo2: [0x606C0020, 0x60770010]
// Bad log lines are reported as "<file>:<line>: <reason>" on stderr; decoding continues and the exit
// status is 1 if any line was bad.
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "retro/hal/linux/canopen.hpp"
#include "retro/hal/linux/cia402.hpp"
#include "retro/hal/linux/socketcan.hpp"
#include "retro_tools/candump_log.hpp"
#include "retro_tools/command.hpp"

namespace {

namespace co = retro::hal::canopen;
namespace ds = retro::hal::cia402;
using retro::hal::CanFrame;
using nlohmann::json;

struct Mappings {
  std::vector<int> nodes{1, 2, 3, 4, 5, 6, 7};
  std::map<std::string, co::PdoMapping> pdo;  // "rpdo1", "tpdo1", ...
};

co::PdoMapping make_map(const std::vector<std::uint32_t>& words) {
  co::PdoMapping m{};
  for (std::size_t i = 0; i < words.size() && i < co::kPdoMaxEntries; ++i) m.entries[i] = co::from_mapping_word(words[i]);
  m.count = static_cast<std::uint8_t>(words.size() < co::kPdoMaxEntries ? words.size() : co::kPdoMaxEntries);
  return m;
}

Mappings default_mappings() {
  Mappings m;
  m.pdo["rpdo1"] = make_map({0x60400010u, 0x60600008u, 0x607A0020u});
  m.pdo["tpdo1"] = make_map({0x60410010u, 0x60610008u, 0x60640020u});
  m.pdo["tpdo2"] = make_map({0x606C0020u, 0x60770010u});
  return m;
}

const char* object_name(std::uint16_t index) {
  switch (index) {
    case 0x6040: return "controlword";
    case 0x6041: return "statusword";
    case 0x6060: return "mode";
    case 0x6061: return "mode_display";
    case 0x6064: return "position_actual";
    case 0x606C: return "velocity_actual";
    case 0x6071: return "target_torque";
    case 0x6077: return "torque_actual";
    case 0x607A: return "target_position";
    case 0x60FF: return "target_velocity";
    case 0x603F: return "error_code";
    case 0x1001: return "error_register";
    case 0x1008: return "device_name";
    case 0x1017: return "heartbeat_producer_ms";
    default: return nullptr;
  }
}
bool object_signed(std::uint16_t index) {
  return index == 0x6060 || index == 0x6061 || index == 0x6064 || index == 0x606C || index == 0x6071 ||
         index == 0x6077 || index == 0x607A || index == 0x60FF;
}
const char* command_name(ds::Command c) {
  switch (c) {
    case ds::Command::none: return "none";
    case ds::Command::shutdown: return "shutdown";
    case ds::Command::switch_on: return "switch_on/enable_off";
    case ds::Command::enable_operation: return "enable_operation";
    case ds::Command::disable_voltage: return "disable_voltage";
    case ds::Command::quick_stop: return "quick_stop";
    case ds::Command::disable_operation: return "disable_operation";
  }
  return "?";
}
const char* abort_text(std::uint32_t c) {
  switch (c) {
    case co::sdo_abort::toggle_bit: return "toggle bit not alternated";
    case co::sdo_abort::timeout: return "SDO protocol timed out";
    case co::sdo_abort::invalid_command: return "command specifier not valid";
    case co::sdo_abort::out_of_memory: return "out of memory";
    case co::sdo_abort::unsupported_access: return "unsupported access";
    case co::sdo_abort::write_only: return "write only";
    case co::sdo_abort::read_only: return "read only";
    case co::sdo_abort::no_object: return "object does not exist";
    case co::sdo_abort::cannot_map: return "object cannot be mapped";
    case co::sdo_abort::pdo_too_long: return "PDO length exceeded";
    case co::sdo_abort::length_mismatch: return "length does not match";
    case co::sdo_abort::length_too_high: return "length too high";
    case co::sdo_abort::length_too_low: return "length too low";
    case co::sdo_abort::no_subindex: return "sub-index does not exist";
    case co::sdo_abort::value_range: return "value range exceeded";
    case co::sdo_abort::general: return "general error";
    case co::sdo_abort::device_state: return "not possible in the device state";
    default: return "abort";
  }
}
std::string hex(const std::uint8_t* p, std::size_t n) {
  std::string s;
  char b[4];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02X", p[i]);
    s += b;
  }
  return s;
}
std::string hex_u(unsigned long long v, int width) {
  char b[32];
  std::snprintf(b, sizeof b, "0x%0*llX", width, v);
  return b;
}

// Decodes one frame into a text line and a JSON object.
void decode(const CanFrame& f, const Mappings& maps, std::string& text, json& j) {
  std::ostringstream t;
  const co::FrameClass c = co::classify(f);
  j["kind"] = co::to_string(c.kind);
  if (c.node) j["node"] = c.node;
  switch (c.kind) {
    case co::FrameKind::error: {
      retro::hal::CanErrorInfo e{};
      (void)retro::hal::decode_error_frame(f, e);
      t << "ERROR class=" << hex_u(f.id, 3);
      std::vector<std::string> what;
      if (e.bus_off) what.push_back("bus_off");
      if (e.error_passive) what.push_back("error_passive");
      if (e.error_warning) what.push_back("error_warning");
      if (e.controller_overflow) what.push_back("controller_overflow");
      if (e.restarted) what.push_back("restarted");
      if (e.back_to_active) what.push_back("error_active");
      if (e.no_ack) what.push_back("no_ack");
      if (e.protocol_violation) what.push_back("protocol_violation");
      if (e.lost_arbitration) what.push_back("lost_arbitration");
      if (e.tx_timeout) what.push_back("tx_timeout");
      for (const auto& w : what) t << ' ' << w;
      j["errors"] = what;
      break;
    }
    case co::FrameKind::nmt: {
      co::NmtCommand cmd{};
      std::uint8_t node = 0;
      if (co::decode_nmt(f, cmd, node) != co::CodecStatus::ok) {
        t << "NMT malformed len=" << int(f.len) << " data=" << hex(f.data.data(), f.len);
        j["malformed"] = true;
        break;
      }
      t << "NMT " << co::to_string(cmd) << " node=" << (node == 0 ? std::string("all") : std::to_string(node));
      j["command"] = co::to_string(cmd);
      j["target"] = node;
      break;
    }
    case co::FrameKind::sync: {
      std::uint8_t counter = 0;
      if (co::decode_sync(f, counter) != co::CodecStatus::ok) {
        t << "SYNC malformed len=" << int(f.len);
        j["malformed"] = true;
        break;
      }
      t << "SYNC";
      if (f.len == 1) {
        t << " counter=" << int(counter);
        j["counter"] = counter;
      }
      break;
    }
    case co::FrameKind::emcy: {
      std::uint8_t node = 0;
      co::Emcy e{};
      if (co::decode_emcy(f, node, e) != co::CodecStatus::ok) {
        t << "EMCY node=" << int(c.node) << " malformed len=" << int(f.len);
        j["malformed"] = true;
        break;
      }
      t << "EMCY node=" << int(node) << " code=" << hex_u(e.code, 4) << (e.code == 0 ? " (error reset)" : "")
        << " register=" << hex_u(e.error_register, 2) << " vendor=" << hex(e.vendor.data(), 5);
      j["code"] = e.code;
      j["error_register"] = e.error_register;
      break;
    }
    case co::FrameKind::heartbeat: {
      std::uint8_t node = 0;
      co::NmtState s{};
      if (co::decode_heartbeat(f, node, s) != co::CodecStatus::ok) {
        t << "HEARTBEAT node=" << int(c.node) << " malformed len=" << int(f.len) << " data=" << hex(f.data.data(), f.len);
        j["malformed"] = true;
        break;
      }
      t << "HEARTBEAT node=" << int(node) << " state=" << co::to_string(s);
      j["state"] = co::to_string(s);
      break;
    }
    case co::FrameKind::sdo_rx:
    case co::FrameKind::sdo_tx: {
      std::uint8_t node = 0;
      co::SdoFrame s{};
      if (co::decode_sdo(f, node, s) != co::CodecStatus::ok) {
        t << co::to_string(c.kind) << " node=" << int(c.node) << " malformed/unsupported data=" << hex(f.data.data(), f.len);
        j["malformed"] = true;
        break;
      }
      t << co::to_string(c.kind) << " node=" << int(node) << ' ' << co::to_string(s.command);
      j["command"] = co::to_string(s.command);
      const bool mux = s.command == co::SdoCommand::download_initiate || s.command == co::SdoCommand::upload_initiate ||
                       s.command == co::SdoCommand::abort;
      if (mux) {
        char b[16];
        std::snprintf(b, sizeof b, "0x%04X:%02X", s.index, s.subindex);
        t << ' ' << b;
        j["index"] = s.index;
        j["subindex"] = s.subindex;
        if (const char* n = object_name(s.index)) t << " (" << n << ')';
      }
      if (s.command == co::SdoCommand::abort) {
        t << " code=" << hex_u(s.abort_code, 8) << " (" << abort_text(s.abort_code) << ')';
        j["abort_code"] = s.abort_code;
      } else if (s.expedited) {
        std::uint32_t v = 0;
        for (std::size_t i = 0; i < s.data_len; ++i) v |= static_cast<std::uint32_t>(s.data[i]) << (8 * i);
        t << " expedited " << int(s.data_len) << " byte" << (s.data_len == 1 ? "" : "s") << " = " << hex_u(v, 2 * s.data_len)
          << " (" << v << ')';
        j["value"] = v;
        j["bytes"] = s.data_len;
      } else if (s.command == co::SdoCommand::download_segment || s.command == co::SdoCommand::upload_segment) {
        t << " toggle=" << int(s.toggle);
        j["toggle"] = s.toggle;
        const bool data = (s.command == co::SdoCommand::download_segment) == s.request;
        if (data) {
          t << " last=" << int(s.last) << " data=" << hex(s.data.data(), s.data_len) << " \""
            << std::string(reinterpret_cast<const char*>(s.data.data()), s.data_len) << '"';
          j["last"] = s.last;
          j["data"] = hex(s.data.data(), s.data_len);
        }
      } else if (s.size_indicated) {
        t << " segmented size=" << s.size;
        j["size"] = s.size;
      }
      break;
    }
    case co::FrameKind::tpdo:
    case co::FrameKind::rpdo: {
      const std::string name = std::string(c.kind == co::FrameKind::tpdo ? "tpdo" : "rpdo") + std::to_string(c.pdo_number);
      std::string upper = name;
      for (char& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      t << upper << " node=" << int(c.node);
      j["pdo"] = name;
      const auto it = maps.pdo.find(name);
      bool known_node = false;
      for (int n : maps.nodes) known_node = known_node || n == c.node;
      if (it == maps.pdo.end() || !known_node) {
        t << " data=" << hex(f.data.data(), f.len) << " (no mapping configured)";
        j["data"] = hex(f.data.data(), f.len);
        break;
      }
      std::uint64_t raw[co::kPdoMaxEntries] = {};
      if (co::unpack_pdo(it->second, f, raw) != co::CodecStatus::ok) {
        t << " LENGTH MISMATCH len=" << int(f.len) << " expected=" << it->second.bytes() << " data=" << hex(f.data.data(), f.len);
        j["length_mismatch"] = true;
        j["data"] = hex(f.data.data(), f.len);
        break;
      }
      for (std::size_t k = 0; k < it->second.count; ++k) {
        const co::PdoEntry& e = it->second.entries[k];
        const char* n = object_name(e.index);
        std::string key = n ? n : hex_u(e.index, 4);
        const std::int64_t v = object_signed(e.index) ? co::sign_extend(raw[k], e.bits) : static_cast<std::int64_t>(raw[k]);
        j[key] = v;
        if (e.index == ds::object::statusword) {
          t << ' ' << key << '=' << hex_u(static_cast<unsigned long long>(v), 4) << " ("
            << ds::to_string(ds::decode_statusword(static_cast<std::uint16_t>(v))) << ')';
          j["power_state"] = ds::to_string(ds::decode_statusword(static_cast<std::uint16_t>(v)));
        } else if (e.index == ds::object::controlword) {
          const auto cw = static_cast<std::uint16_t>(v);
          const char* cmd = (cw & ds::cw::fault_reset_bit) ? "fault_reset" : command_name(ds::decode_controlword(cw));
          t << ' ' << key << '=' << hex_u(static_cast<unsigned long long>(v), 4) << " (" << cmd << ')';
          j["command"] = cmd;
        } else {
          t << ' ' << key << '=' << v;
        }
      }
      break;
    }
    case co::FrameKind::unknown: {
      t << "UNKNOWN id=" << hex_u(f.id, (f.flags & retro::hal::can_flag::extended) ? 8 : 3)
        << ((f.flags & retro::hal::can_flag::rtr) ? " RTR" : "") << " len=" << int(f.len) << " data=" << hex(f.data.data(), f.len);
      j["id"] = f.id;
      break;
    }
  }
  if (f.flags & retro::hal::can_flag::fd) {
    t << " [FD" << ((f.flags & retro::hal::can_flag::brs) ? " BRS" : "") << ']';
    j["fd"] = true;
  }
  text = t.str();
}

bool load_config(const std::string& path, Mappings& m, std::string& err) {
  try {
    const YAML::Node y = YAML::LoadFile(path);
    if (y["nodes"]) {
      m.nodes.clear();
      for (const auto& n : y["nodes"]) {
        const int v = n.as<int>();
        if (v < 1 || v > 127) {
          err = path + ": line " + std::to_string(n.Mark().line + 1) + ": field 'nodes': node id " + std::to_string(v) +
                " outside 1..127";
          return false;
        }
        m.nodes.push_back(v);
      }
    }
    for (const char* key : {"rpdo1", "rpdo2", "rpdo3", "rpdo4", "tpdo1", "tpdo2", "tpdo3", "tpdo4"}) {
      if (!y[key]) continue;
      std::vector<std::uint32_t> words;
      for (const auto& w : y[key]) words.push_back(w.as<std::uint32_t>());
      const co::PdoMapping map = make_map(words);
      if (words.size() > co::kPdoMaxEntries || !map.valid(retro::hal::kCanFdMaxData)) {
        err = path + ": line " + std::to_string(y[key].Mark().line + 1) + ": field '" + key +
              "': mapping must have at most 8 entries of 8, 16 or 32 bits";
        return false;
      }
      m.pdo[key] = map;
    }
  } catch (const YAML::Exception& e) {
    err = path + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg;
    return false;
  }
  return true;
}

void emit(const CanFrame& f, const std::string& stamp, const std::string& iface, const Mappings& maps, bool as_json) {
  std::string text;
  json j;
  decode(f, maps, text, j);
  if (as_json) {
    j["time"] = stamp;
    j["interface"] = iface;
    std::cout << j.dump() << '\n';
  } else {
    std::cout << stamp << ' ' << iface << ' ' << text << '\n';
  }
}

int run_candump(int argc, char** argv) {
  CLI::App app{"Decode CANopen / CiA 402 traffic from a `candump -L` log or a live SocketCAN interface",
               "retro candump"};
  std::string log, iface, config;
  bool as_json = false;
  long count = 0;
  double duration = 0;
  app.add_option("log", log, "candump -L log file ('-' for stdin)");
  app.add_option("-i,--interface", iface, "decode live frames from this SocketCAN interface");
  app.add_option("-c,--config", config, "YAML file with node ids and PDO mappings");
  app.add_flag("--json", as_json, "one JSON object per frame");
  app.add_option("-n,--count", count, "live: stop after this many frames (0 = no limit)")->check(CLI::NonNegativeNumber);
  app.add_option("-t,--duration", duration, "live: stop after this many seconds (0 = no limit)")->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  if (log.empty() == iface.empty()) {
    std::cerr << "retro candump: give either a log file or --interface\n";
    return 1;
  }
  Mappings maps = default_mappings();
  if (!config.empty()) {
    std::string err;
    if (!load_config(config, maps, err)) {
      std::cerr << "retro candump: " << err << '\n';
      return 1;
    }
  }
  if (!iface.empty()) {
    retro::hal::SocketCan s;
    retro::hal::SocketCanConfig c{};
    c.interface = iface.c_str();
    c.fd = true;
    retro::hal::CanStatus st = s.open(c);
    if (st == retro::hal::CanStatus::fd_not_supported) {
      c.fd = false;
      st = s.open(c);
    }
    if (st != retro::hal::CanStatus::ok) {
      std::cerr << "retro candump: --interface " << iface << ": " << retro::hal::to_string(st) << " ("
                << std::strerror(s.last_errno()) << ")\n";
      return 1;
    }
    const auto t0 = std::chrono::steady_clock::now();
    long seen = 0;
    CanFrame frames[64];
    for (;;) {
      if (duration > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= duration) break;
      if (s.wait_readable(100'000'000) != retro::hal::CanStatus::ok) continue;
      std::size_t n = 0;
      if (s.receive(frames, 64, n) != retro::hal::CanStatus::ok) {
        std::cerr << "retro candump: receive failed: " << std::strerror(s.last_errno()) << '\n';
        return 2;
      }
      for (std::size_t i = 0; i < n; ++i) {
        char stamp[32];
        std::snprintf(stamp, sizeof stamp, "(%lld.%06lld)", static_cast<long long>(frames[i].stamp / 1000000000),
                      static_cast<long long>((frames[i].stamp / 1000) % 1000000));
        emit(frames[i], stamp, iface, maps, as_json);
        if (count > 0 && ++seen >= count) return 0;
      }
    }
    return 0;
  }
  std::ifstream file;
  std::istream* in = &std::cin;
  if (log != "-") {
    file.open(log);
    if (!file) {
      std::cerr << "retro candump: " << log << ": cannot open (" << std::strerror(errno) << ")\n";
      return 1;
    }
    in = &file;
  }
  std::string line;
  long lineno = 0, bad = 0;
  while (std::getline(*in, line)) {
    ++lineno;
    retro::tools::CandumpLine parsed;
    bool blank = false;
    const std::string err = retro::tools::parse_candump_line(line, parsed, blank);
    if (blank) continue;
    if (!err.empty()) {
      std::cerr << (log == "-" ? "<stdin>" : log) << ':' << lineno << ": " << err << '\n';
      ++bad;
      continue;
    }
    emit(parsed.frame, parsed.stamp, parsed.interface, maps, as_json);
  }
  if (bad > 0) {
    std::cerr << "retro candump: " << bad << " bad line" << (bad == 1 ? "" : "s") << '\n';
    return 1;
  }
  return 0;
}

}  // namespace

RETRO_TOOL_COMMAND(candump, "Decode CANopen/CiA 402 frames from a candump -L log or a live interface", run_candump)
