// can-utils `candump -L` log lines. See candump_log.hpp.
#include "retro_tools/candump_log.hpp"

#include <cstdio>
#include <sstream>

namespace retro::tools {

namespace {

int hexval(char ch) {
  if (ch >= '0' && ch <= '9') return ch - '0';
  if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
  if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
  return -1;
}

}  // namespace

std::string parse_candump_frame(const std::string& s, hal::CanFrame& f) {
  f = hal::CanFrame{};
  const auto hash = s.find('#');
  if (hash == std::string::npos) return "no '#' in frame '" + s + "'";
  const std::string id = s.substr(0, hash);
  if (id.size() != 3 && id.size() != 8) return "identifier '" + id + "' must have 3 or 8 hex digits";
  std::uint32_t v = 0;
  for (char ch : id) {
    const int h = hexval(ch);
    if (h < 0) return "identifier '" + id + "' is not hexadecimal";
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  if (id.size() == 8) {
    // Bit 29 is can-utils' CAN_ERR_FLAG; bits 30 and 31 (EFF, RTR in the kernel's id word) are dropped.
    f.flags = (v & 0x20000000u) ? hal::can_flag::error : hal::can_flag::extended;
    v &= 0x1FFFFFFFu;
  } else if (v > 0x7FF) {
    return "11-bit identifier " + id + " above 0x7FF";
  }
  f.id = v;
  std::size_t pos = hash + 1;
  std::size_t max = 8;
  if (pos < s.size() && s[pos] == '#') {  // CAN FD
    if (pos + 1 >= s.size() || hexval(s[pos + 1]) < 0) return "CAN FD frame without a flags nibble";
    const int fl = hexval(s[pos + 1]);
    f.flags = static_cast<std::uint8_t>(f.flags | hal::can_flag::fd | ((fl & 1) ? hal::can_flag::brs : 0) |
                                        ((fl & 2) ? hal::can_flag::esi : 0));
    pos += 2;
    max = 64;
  } else if (pos < s.size() && (s[pos] == 'R' || s[pos] == 'r')) {
    f.flags = static_cast<std::uint8_t>(f.flags | hal::can_flag::rtr);
    if (pos + 1 < s.size()) {
      const int l = hexval(s[pos + 1]);
      if (l < 0 || l > 8 || pos + 2 != s.size()) return "bad RTR length in '" + s + "'";
      f.len = static_cast<std::uint8_t>(l);
    }
    return {};
  }
  std::size_t n = 0;
  while (pos < s.size()) {
    if (s[pos] == '.') {
      ++pos;
      continue;
    }
    if (pos + 1 >= s.size()) return "odd number of hex digits in data of '" + s + "'";
    const int hi = hexval(s[pos]), lo = hexval(s[pos + 1]);
    if (hi < 0 || lo < 0) return "data of '" + s + "' is not hexadecimal";
    if (n >= max) return "more than " + std::to_string(max) + " data bytes in '" + s + "'";
    f.data[n++] = static_cast<std::uint8_t>(hi * 16 + lo);
    pos += 2;
  }
  if ((f.flags & hal::can_flag::fd) && !hal::is_valid_fd_length(n))
    return "CAN FD length " + std::to_string(n) + " is not a valid FD length";
  f.len = static_cast<std::uint8_t>(n);
  return {};
}

std::string format_candump_frame(const hal::CanFrame& f) {
  char buf[16];
  const bool long_id = (f.flags & (hal::can_flag::extended | hal::can_flag::error)) != 0;
  const std::uint32_t word = f.id | ((f.flags & hal::can_flag::error) ? 0x20000000u : 0u);
  std::snprintf(buf, sizeof buf, long_id ? "%08X" : "%03X", static_cast<unsigned>(word));
  std::string s = buf;
  if (f.flags & hal::can_flag::rtr) {
    s += "#R";
    if (f.len > 0) s += static_cast<char>('0' + f.len);
    return s;
  }
  if (f.flags & hal::can_flag::fd) {
    const int fl = ((f.flags & hal::can_flag::brs) ? 1 : 0) | ((f.flags & hal::can_flag::esi) ? 2 : 0);
    std::snprintf(buf, sizeof buf, "##%X", fl);
    s += buf;
  } else {
    s += '#';
  }
  for (std::size_t i = 0; i < f.len && i < f.data.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%02X", f.data[i]);
    s += buf;
  }
  return s;
}

std::string parse_candump_line(const std::string& raw, CandumpLine& out, bool& blank) {
  std::string line = raw;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  blank = line.find_first_not_of(" \t") == std::string::npos;
  if (blank) return {};
  std::istringstream ls(line);
  std::string frame, extra;
  out = CandumpLine{};
  ls >> out.stamp >> out.interface >> frame;
  if (out.stamp.size() < 3 || out.stamp.front() != '(' || out.stamp.back() != ')')
    return "expected '(seconds.micros)' timestamp";
  if (out.interface.empty() || frame.empty()) return "expected '(time) interface frame'";
  std::string err = parse_candump_frame(frame, out.frame);
  if (!err.empty()) return err;
  if ((ls >> extra) && extra != "R" && extra != "T") return "unexpected text after the frame: '" + extra + "'";
  return {};
}

}  // namespace retro::tools
