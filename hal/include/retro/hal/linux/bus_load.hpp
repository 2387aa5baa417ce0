#pragma once
// Bit counts of CAN frames on the wire, for bus-load budgets.
//
// Classic CAN base frame (11-bit id) with n data bytes: 47 + 8n bits (SOF 1, id 11, RTR 1, IDE 1, r0 1,
// DLC 4, data 8n, CRC 15, CRC delimiter 1, ACK 2, EOF 7, intermission 3); worst-case bit stuffing adds
// floor((34 + 8n - 1) / 4) bits (SOF to end of CRC). So 8 bytes: 111 bits, 135 worst case.
// CAN FD base frame: arbitration phase (SOF, id 11, RRS, IDE, FDF, res, BRS = 17 bits) and the end (ACK 2,
// EOF 7, intermission 3 = 12 bits) at the nominal rate; ESI, DLC 4, data 8n, stuff count 4, CRC 17 (n <= 16)
// or 21, its fixed stuff bits (6 or 7) and the CRC delimiter at the data rate when BRS is set.
#include <cstddef>
#include <cstdint>

#include "retro/hal/linux/can_frame.hpp"

namespace retro::hal {

[[nodiscard]] constexpr std::uint32_t classic_frame_bits(std::size_t n, bool worst_case_stuffing) noexcept {
  const auto bits = static_cast<std::uint32_t>(47 + 8 * n);
  if (!worst_case_stuffing) return bits;
  return bits + static_cast<std::uint32_t>((34 + 8 * n - 1) / 4);
}

struct FdFrameBits {
  std::uint32_t nominal_bits = 0;  // sent at the nominal (arbitration) bit rate
  std::uint32_t data_bits = 0;     // sent at the data bit rate (when BRS), else also nominal
};
// n must be a valid CAN FD length. Dynamic stuff bits of the worst case are added to both phases.
[[nodiscard]] constexpr FdFrameBits fd_frame_bits(std::size_t n, bool worst_case_stuffing) noexcept {
  FdFrameBits b{};
  b.nominal_bits = 17 + 12;
  const auto crc = static_cast<std::uint32_t>(n <= 16 ? 17 : 21);
  const auto fixed_stuff = static_cast<std::uint32_t>(n <= 16 ? 6 : 7);
  b.data_bits = static_cast<std::uint32_t>(1 + 4 + 8 * n) + 4 + crc + fixed_stuff + 1;
  if (worst_case_stuffing) {
    b.nominal_bits += (17 - 1) / 4;
    b.data_bits += static_cast<std::uint32_t>((1 + 4 + 8 * n) / 4);
  }
  return b;
}

// Seconds on the wire for one frame.
[[nodiscard]] constexpr double classic_frame_seconds(std::size_t n, double bitrate, bool worst) noexcept {
  return classic_frame_bits(n, worst) / bitrate;
}
[[nodiscard]] constexpr double fd_frame_seconds(std::size_t n, double nominal_rate, double data_rate, bool brs,
                                                bool worst) noexcept {
  const FdFrameBits b = fd_frame_bits(n, worst);
  return b.nominal_bits / nominal_rate + b.data_bits / (brs ? data_rate : nominal_rate);
}

// What went over one bus: frames, payload bytes and wire bits (base-id frames, the counts above), for
// bus-load figures. One tally serves every transport that counts (the in-memory bus, the SocketCAN
// lockstep link), so their figures are computed the same way.
struct WireTally {
  std::uint64_t frames = 0;
  std::uint64_t payload_bytes = 0;
  std::uint64_t nominal_bits[2] = {0, 0};  // [no stuffing, worst-case stuffing]
  std::uint64_t data_bits[2] = {0, 0};     // FD data phase with BRS

  constexpr void add(const CanFrame& f) noexcept {
    ++frames;
    payload_bytes += f.len;
    for (int w = 0; w < 2; ++w) {
      if ((f.flags & can_flag::fd) != 0) {
        const FdFrameBits b = fd_frame_bits(f.len, w == 1);
        nominal_bits[w] += b.nominal_bits;
        ((f.flags & can_flag::brs) != 0 ? data_bits[w] : nominal_bits[w]) += b.data_bits;
      } else {
        nominal_bits[w] += classic_frame_bits(f.len, w == 1);
      }
    }
  }
  // Seconds on the wire of every frame counted, at the given bit rates (bit/s; the FD data phase at
  // data_rate when BRS is set); worst_case: with the worst-case bit stuffing.
  [[nodiscard]] constexpr double seconds(double nominal_rate, double data_rate, bool worst_case) const noexcept {
    const int w = worst_case ? 1 : 0;
    return static_cast<double>(nominal_bits[w]) / nominal_rate + static_cast<double>(data_bits[w]) / data_rate;
  }
};

}  // namespace retro::hal
