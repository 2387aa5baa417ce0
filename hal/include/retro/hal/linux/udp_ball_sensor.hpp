#pragma once
// Ball observations from an external vision process over UDP (packet format: ball_packet.hpp),
// implementing the HAL ball-sensor contract.
//
// read() drains the non-blocking socket (at most kUdpBallBatch datagrams per call), validates each
// packet and drops and counts: short, long, bad magic/version/checksum/flags, stale (stamp older than
// max_age at arrival, or more than max_future ahead), out of order (sequence not newer than the last
// accepted, modulo 2^32), out of range (non-finite or outside the workspace box). Accepted observations
// go to a fixed ring; nothing allocates after open().
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/hal/ball_sensor.hpp"
#include "retro/hal/clock.hpp"

namespace retro::hal {

inline constexpr std::size_t kUdpBallBatch = 64;
inline constexpr std::size_t kUdpBallRing = 128;

struct UdpBallSensorConfig {
  const char* address = "127.0.0.1";  // IPv4 address to bind
  std::uint16_t port = 47800;         // 0: any free port (see port())
  Nanoseconds max_age = 100'000'000;  // older stamps at arrival are stale
  Nanoseconds max_future = 5'000'000; // stamps this far ahead of the clock are rejected too
  Nanoseconds freshness = 200'000'000;  // read() returns stale when nothing arrived for this long
  double bound_m = 10.0;              // |x|, |y|, |z| must not exceed this
};

struct UdpBallCounters {
  std::uint64_t received = 0, accepted = 0;
  std::uint64_t short_packets = 0, long_packets = 0, bad_header = 0, bad_checksum = 0;
  std::uint64_t stale = 0, out_of_order = 0, out_of_range = 0, overflow = 0;
};

class UdpBallSensor final : public BallSensor {
 public:
  // `clock` provides now() for the freshness checks (the MonotonicClock in deployment).
  explicit UdpBallSensor(Clock& clock) noexcept : clock_(clock) {}
  ~UdpBallSensor() override;
  UdpBallSensor(const UdpBallSensor&) = delete;
  UdpBallSensor& operator=(const UdpBallSensor&) = delete;

  // invalid_argument (bad address or config), io_error (socket/bind failed; errno in last_errno()).
  Status open(const UdpBallSensorConfig& config) noexcept;
  void close() noexcept;
  [[nodiscard]] std::uint16_t port() const noexcept { return port_; }
  [[nodiscard]] int last_errno() const noexcept { return errno_; }

  Status read(BallObservation* out, std::size_t capacity, std::size_t& count) noexcept override;
  [[nodiscard]] std::uint64_t dropped() const noexcept override;
  [[nodiscard]] const UdpBallCounters& counters() const noexcept { return counters_; }

 private:
  void accept(const std::uint8_t* p, std::size_t n, Nanoseconds now) noexcept;
  Clock& clock_;
  UdpBallSensorConfig config_{};
  int fd_ = -1;
  int errno_ = 0;
  std::uint16_t port_ = 0;
  std::array<BallObservation, kUdpBallRing> ring_{};
  std::size_t head_ = 0, size_ = 0;
  bool have_last_ = false;
  std::uint32_t last_sequence_ = 0;
  Nanoseconds last_arrival_ = 0;
  Nanoseconds opened_at_ = 0;
  UdpBallCounters counters_{};
};

}  // namespace retro::hal
