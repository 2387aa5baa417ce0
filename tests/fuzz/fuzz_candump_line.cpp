// Fuzz target: the `retro candump` log-line parser (host_tools/src/common/candump_log.cpp), the one file
// format the tools read that comes from another program (can-utils' `candump -L`).
//
// Input: text, split into lines at '\n'; each line is parsed by parse_candump_line, and every 3rd byte
// sequence between spaces is also given to parse_candump_frame alone. Invariants besides ASan/UBSan:
//   * a frame that parses is one the codec can hold: classic <= 8 bytes, FD a valid DLC length <= 64,
//     an 11-bit id <= 0x7FF unless extended/error (29 bits), no RTR on FD;
//   * it round-trips: format_candump_frame(f) parses again to the same id, flags, length and data;
//   * a line that parses has a "(...)" stamp and a non-empty interface.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "retro_tools/candump_log.hpp"

namespace {

using retro::hal::CanFrame;
namespace flag = retro::hal::can_flag;

void check_frame(const CanFrame& f) {
  const bool fd = (f.flags & flag::fd) != 0;
  RETRO_FUZZ_CHECK(fd ? (f.len <= 64 && retro::hal::is_valid_fd_length(f.len)) : f.len <= 8);
  RETRO_FUZZ_CHECK(!(fd && (f.flags & flag::rtr)));
  if ((f.flags & (flag::extended | flag::error)) == 0) RETRO_FUZZ_CHECK(f.id <= 0x7FFu);
  RETRO_FUZZ_CHECK(f.id <= 0x1FFFFFFFu);
  CanFrame g{};
  const std::string text = retro::tools::format_candump_frame(f);
  RETRO_FUZZ_CHECK(retro::tools::parse_candump_frame(text, g).empty());
  RETRO_FUZZ_CHECK(g.id == f.id && g.flags == f.flags && g.len == f.len);
  if ((f.flags & flag::rtr) == 0)
    for (std::size_t i = 0; i < f.len; ++i) RETRO_FUZZ_CHECK(g.data[i] == f.data[i]);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::size_t start = 0;
  int field = 0;
  while (start <= input.size()) {
    std::size_t end = input.find('\n', start);
    if (end == std::string::npos) end = input.size();
    const std::string line = input.substr(start, end - start);
    retro::tools::CandumpLine parsed;
    bool blank = false;
    if (retro::tools::parse_candump_line(line, parsed, blank).empty() && !blank) {
      RETRO_FUZZ_CHECK(parsed.stamp.size() >= 3 && parsed.stamp.front() == '(' && parsed.stamp.back() == ')');
      RETRO_FUZZ_CHECK(!parsed.interface.empty());
      check_frame(parsed.frame);
    }
    // The frame parser alone, on words of the line (frames without the stamp and interface around them).
    std::size_t w = 0;
    while (w < line.size()) {
      const std::size_t e = std::min(line.find(' ', w), line.size());
      if (++field % 3 == 0) {
        CanFrame f{};
        if (retro::tools::parse_candump_frame(line.substr(w, e - w), f).empty()) check_frame(f);
      }
      w = e + 1;
    }
    start = end + 1;
  }
  return 0;
}
