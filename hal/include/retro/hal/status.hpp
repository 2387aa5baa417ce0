#pragma once
// Status codes of the hardware abstraction layer. Every HAL call returns one; none throws.
#include <cstdint>

namespace retro::hal {

enum class Status : std::uint8_t {
  ok = 0,
  no_data,           // nothing new to read (not an error for a poll)
  not_ready,         // the device is not in a state that accepts this call (e.g. write before enable)
  invalid_argument,  // a value is NaN, infinite, out of its documented range, or a mode is unsupported
  timeout,           // a deadline passed (heartbeat, SDO answer, sensor freshness)
  stale,             // data is older than the configured freshness limit
  fault,             // the device reports a fault (drive fault, EMCY, plant integration failure)
  bus_error,         // transport-level failure (bus-off, error-passive, socket error)
  overrun,           // a real-time deadline was missed
  not_supported,     // the backend does not implement this optional feature
  io_error,          // an operating-system call failed
};

[[nodiscard]] constexpr const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::ok: return "ok";
    case Status::no_data: return "no_data";
    case Status::not_ready: return "not_ready";
    case Status::invalid_argument: return "invalid_argument";
    case Status::timeout: return "timeout";
    case Status::stale: return "stale";
    case Status::fault: return "fault";
    case Status::bus_error: return "bus_error";
    case Status::overrun: return "overrun";
    case Status::not_supported: return "not_supported";
    case Status::io_error: return "io_error";
  }
  return "unknown";
}

}  // namespace retro::hal
