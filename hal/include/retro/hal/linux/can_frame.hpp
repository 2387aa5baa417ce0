#pragma once
// A CAN / CAN FD frame as the deployment backend sees it, independent of the kernel's struct layout so
// that the codec layer (canopen.hpp, cia402.hpp) is pure and testable without SocketCAN.
//
// Error frames (flag `error`) carry the kernel's error class in `id` and its details in data[0..7]
// (linux/can/error.h); decode them with decode_error_frame().
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/hal/clock.hpp"

namespace retro::hal {

namespace can_flag {
inline constexpr std::uint8_t extended = 1u << 0;  // 29-bit identifier
inline constexpr std::uint8_t rtr = 1u << 1;       // remote transmission request (classic CAN only)
inline constexpr std::uint8_t fd = 1u << 2;        // CAN FD frame (up to 64 data bytes)
inline constexpr std::uint8_t brs = 1u << 3;       // CAN FD bit-rate switch
inline constexpr std::uint8_t esi = 1u << 4;       // CAN FD error state indicator
inline constexpr std::uint8_t error = 1u << 5;     // kernel error frame (see decode_error_frame)
}  // namespace can_flag

inline constexpr std::size_t kCanMaxData = 8;
inline constexpr std::size_t kCanFdMaxData = 64;

struct CanFrame {
  std::uint32_t id = 0;    // identifier without flag bits (11 or 29 bits), or the error class
  std::uint8_t len = 0;    // data bytes: 0..8 classic, one of 0..8,12,16,20,24,32,48,64 for FD
  std::uint8_t flags = 0;  // can_flag bits
  std::array<std::uint8_t, kCanFdMaxData> data{};
  Nanoseconds stamp = 0;  // receive time (kernel timestamp, CLOCK_REALTIME ns) or 0 when unknown
};

// True for a length a CAN FD frame can carry (DLC 0..15 -> 0..8,12,16,20,24,32,48,64).
[[nodiscard]] constexpr bool is_valid_fd_length(std::size_t n) noexcept {
  return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
}
// Smallest valid CAN FD length >= n (64 for n > 64, which the caller must reject).
[[nodiscard]] constexpr std::size_t fd_round_up_length(std::size_t n) noexcept {
  constexpr std::size_t lens[] = {8, 12, 16, 20, 24, 32, 48, 64};
  for (std::size_t l : lens)
    if (n <= l) return n <= 8 ? n : l;
  return 64;
}

// Structural validity: identifier range, length range for the frame type, RTR only on classic frames.
[[nodiscard]] constexpr bool is_well_formed(const CanFrame& f) noexcept {
  if (f.flags & can_flag::error) return f.len <= kCanMaxData;
  const std::uint32_t id_max = (f.flags & can_flag::extended) ? 0x1FFFFFFFu : 0x7FFu;
  if (f.id > id_max) return false;
  if (f.flags & can_flag::fd) return is_valid_fd_length(f.len) && !(f.flags & can_flag::rtr);
  return f.len <= kCanMaxData && !(f.flags & (can_flag::brs | can_flag::esi));
}

// ---- kernel error frames (values of linux/can/error.h; socketcan.cpp static_asserts that they agree)
namespace can_error_class {
inline constexpr std::uint32_t tx_timeout = 0x001;
inline constexpr std::uint32_t lost_arbitration = 0x002;
inline constexpr std::uint32_t controller = 0x004;  // details in data[1]
inline constexpr std::uint32_t protocol = 0x008;    // details in data[2..3]
inline constexpr std::uint32_t transceiver = 0x010;
inline constexpr std::uint32_t no_ack = 0x020;
inline constexpr std::uint32_t bus_off = 0x040;
inline constexpr std::uint32_t bus_error = 0x080;
inline constexpr std::uint32_t restarted = 0x100;
inline constexpr std::uint32_t counters = 0x200;  // tx/rx error counters in data[6], data[7]
}  // namespace can_error_class
namespace can_error_controller {
inline constexpr std::uint8_t rx_overflow = 0x01;
inline constexpr std::uint8_t tx_overflow = 0x02;
inline constexpr std::uint8_t rx_warning = 0x04;
inline constexpr std::uint8_t tx_warning = 0x08;
inline constexpr std::uint8_t rx_passive = 0x10;
inline constexpr std::uint8_t tx_passive = 0x20;
inline constexpr std::uint8_t active = 0x40;
}  // namespace can_error_controller

struct CanErrorInfo {
  bool bus_off = false;
  bool error_passive = false;   // rx or tx passive
  bool error_warning = false;   // rx or tx warning level
  bool controller_overflow = false;  // rx or tx buffer overflow
  bool restarted = false;       // controller restarted after bus-off
  bool back_to_active = false;  // recovered to error active
  bool no_ack = false;
  bool protocol_violation = false;
  bool lost_arbitration = false;
  bool tx_timeout = false;
  std::uint8_t tx_error_count = 0;
  std::uint8_t rx_error_count = 0;
};

// Decodes an error frame. Returns false (info reset) when `f` is not an error frame.
[[nodiscard]] constexpr bool decode_error_frame(const CanFrame& f, CanErrorInfo& info) noexcept {
  info = CanErrorInfo{};
  if (!(f.flags & can_flag::error)) return false;
  const std::uint32_t c = f.id;
  info.bus_off = (c & can_error_class::bus_off) != 0;
  info.restarted = (c & can_error_class::restarted) != 0;
  info.no_ack = (c & can_error_class::no_ack) != 0;
  info.protocol_violation = (c & can_error_class::protocol) != 0;
  info.lost_arbitration = (c & can_error_class::lost_arbitration) != 0;
  info.tx_timeout = (c & can_error_class::tx_timeout) != 0;
  if (c & can_error_class::controller) {
    const std::uint8_t d = f.data[1];
    info.controller_overflow = (d & (can_error_controller::rx_overflow | can_error_controller::tx_overflow)) != 0;
    info.error_warning = (d & (can_error_controller::rx_warning | can_error_controller::tx_warning)) != 0;
    info.error_passive = (d & (can_error_controller::rx_passive | can_error_controller::tx_passive)) != 0;
    info.back_to_active = (d & can_error_controller::active) != 0;
  }
  if (c & can_error_class::counters) {
    info.tx_error_count = f.data[6];
    info.rx_error_count = f.data[7];
  }
  return true;
}

}  // namespace retro::hal
