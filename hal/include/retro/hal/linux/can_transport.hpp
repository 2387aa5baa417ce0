#pragma once
// The frame transport the CANopen master and the simulated drives talk through: SocketCAN on Linux
// (socketcan.hpp), or an in-memory bus in host tests (sim_hal/drives, memory_can_bus.hpp).
#include <cstddef>
#include <cstdint>

#include "retro/hal/linux/can_frame.hpp"

namespace retro::hal {

enum class CanStatus : std::uint8_t {
  ok = 0,
  would_block,        // send: the transmit queue is full (sent < n); receive: nothing (count == 0) is NOT this
  not_open,           // the transport was not opened (or failed to open)
  no_such_interface,  // the named interface does not exist
  socket_failed,      // socket(PF_CAN) failed: the kernel has no CAN support (modprobe can-raw)
  bind_failed,
  option_failed,      // a setsockopt (filters, error mask, timestamps, FD) was refused
  fd_not_supported,   // CAN FD requested but the interface MTU is not 72 (ip link set DEV mtu 72)
  invalid_frame,      // a frame to send is not well formed (is_well_formed), or FD on a classic socket
  io_error,           // another OS failure (errno kept in last_errno())
  interface_down,     // ENETDOWN: the interface is down
};
[[nodiscard]] constexpr const char* to_string(CanStatus s) noexcept {
  switch (s) {
    case CanStatus::ok: return "ok";
    case CanStatus::would_block: return "would_block";
    case CanStatus::not_open: return "not_open";
    case CanStatus::no_such_interface: return "no_such_interface";
    case CanStatus::socket_failed: return "socket_failed";
    case CanStatus::bind_failed: return "bind_failed";
    case CanStatus::option_failed: return "option_failed";
    case CanStatus::fd_not_supported: return "fd_not_supported";
    case CanStatus::invalid_frame: return "invalid_frame";
    case CanStatus::io_error: return "io_error";
    case CanStatus::interface_down: return "interface_down";
  }
  return "unknown";
}

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  // Queues frames[0..n) in order; `sent` says how many were accepted. ok when all were; would_block
  // when the queue filled (the rest are not sent); invalid_frame at the first malformed frame.
  virtual CanStatus send(const CanFrame* frames, std::size_t n, std::size_t& sent) noexcept = 0;
  // Copies up to `capacity` received frames (oldest first) into out; count may be 0 with ok.
  virtual CanStatus receive(CanFrame* out, std::size_t capacity, std::size_t& count) noexcept = 0;
};

}  // namespace retro::hal
