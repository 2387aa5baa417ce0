#pragma once
// can-utils `candump -L` log lines: "(seconds.micros) interface frame [R|T]", where frame is
// "<id>#<data>", "<id>##<flags><data>" (CAN FD) or "<id>#R[len]" (remote request), as can-utils' lib.c
// writes them: 3 hex digits for an 11-bit id, 8 for a 29-bit one (bit 29 set: an error frame), data as
// hex byte pairs, '.' separators allowed. Used by `retro candump` and fuzzed (tests/fuzz/fuzz_candump_line).
#include <string>

#include "retro/hal/linux/can_frame.hpp"

namespace retro::tools {

// Parses a frame text into f. Returns empty on success, else what is wrong (and f is unspecified):
// no '#', an identifier not of 3 or 8 hex digits, an 11-bit id above 0x7FF, a CAN FD frame without its
// flags nibble, a bad RTR length, non-hex or odd data, more than 8 (classic) or 64 (FD) bytes, or an
// FD length that no DLC encodes.
[[nodiscard]] std::string parse_candump_frame(const std::string& text, hal::CanFrame& f);

// The frame as candump -L writes it (parse_candump_frame's inverse on what it accepts): upper-case hex,
// no separators, FD flags nibble = BRS | ESI << 1, "R" plus the length digit for a remote request with
// a length.
[[nodiscard]] std::string format_candump_frame(const hal::CanFrame& f);

struct CandumpLine {
  std::string stamp;      // "(seconds.micros)", as written
  std::string interface;  // e.g. "vcan0"
  hal::CanFrame frame{};
};

// Parses one log line (a trailing '\r' is ignored). Returns empty on success with `blank` false and `out`
// filled; a line of only blanks gives empty with `blank` true; otherwise what is wrong: no
// "(seconds.micros)" stamp, no interface or frame, a bad frame (above), or text after the frame other
// than can-utils' direction marker R or T.
[[nodiscard]] std::string parse_candump_line(const std::string& line, CandumpLine& out, bool& blank);

}  // namespace retro::tools
