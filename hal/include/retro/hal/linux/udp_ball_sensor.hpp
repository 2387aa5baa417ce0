#pragma once
// Ball observations from an external vision process over UDP (packet format: ball_packet.hpp),
// implementing the HAL ball-sensor contract.
//
// read() drains the non-blocking socket (at most kUdpBallBatch datagrams per call), validates each
// packet and drops and counts: from a source other than the configured camera (camera_address and
// camera_port), short, long, bad magic/version/checksum/flags, stale (stamp older than max_age at
// arrival, or more than max_future ahead), out of order (see the sequence rule), out of range
// (non-finite or outside the workspace box), implausible (faster than max_speed_mps from the previous
// observation). Accepted observations go to a fixed ring; nothing allocates after open().
//
// Sequence rule: a packet is accepted when its exposure stamp is not older than the last accepted one's
// and either its sequence number is 1 .. max_sequence_jump ahead of the last (modulo 2^32), or its stamp
// is strictly newer (a resync, counted: the camera restarted and counts from 0 again, or jumped ahead).
// So a packet with a far-ahead sequence number cannot lock the real camera out: the camera's next frame
// has a newer stamp. What a bad stamp can do is bounded by the stamp window (max_future).
//
// Trips: more than flood_limit datagrams in one read() (from anyone: the camera sends one per frame)
// latches the sensor tripped: read() returns io_error (the controller's stale_ball_sensor safe stop)
// until open() is called again, which is the explicit re-enable.
//
// Plausibility does not authenticate: a forger on the camera's address who sends a consistent track is
// accepted (that needs message authentication, which this version of the packet does not carry).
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
  // The workspace box (m, robot base frame) a ball position must lie in: around the robot and the
  // throwing area in front of it.
  double box_min_m[3] = {-1.0, -3.0, -0.5};
  double box_max_m[3] = {6.0, 3.0, 4.0};
  // Speed bound between two accepted valid observations less than speed_window apart (m/s; a thrown
  // ball flies at 5 to 15 m/s), with a jitter allowance (m) for camera noise; older ones are not compared.
  double max_speed_mps = 40.0;
  double speed_jitter_m = 0.05;
  Nanoseconds speed_window = 100'000'000;
  std::uint32_t max_sequence_jump = 1000;  // frames: a larger step (or a step back) needs a newer stamp
  std::size_t flood_limit = 32;            // datagrams per read() beyond this trip the sensor
  // The camera: only datagrams from this IPv4 address (and port, if not 0) are accepted; nullptr: any.
  const char* camera_address = nullptr;
  std::uint16_t camera_port = 0;
};

struct UdpBallCounters {
  std::uint64_t received = 0, accepted = 0;
  std::uint64_t short_packets = 0, long_packets = 0, bad_header = 0, bad_checksum = 0;
  std::uint64_t stale = 0, out_of_order = 0, out_of_range = 0, overflow = 0;
  std::uint64_t foreign_source = 0, implausible = 0;
  std::uint64_t resyncs = 0;      // accepted packets whose sequence broke the step rule (restart or jump)
  std::uint64_t flood_trips = 0;  // read() calls that tripped on the flood limit
};

class UdpBallSensor final : public BallSensor {
 public:
  // `clock` provides now() for the freshness checks (the MonotonicClock in deployment).
  explicit UdpBallSensor(Clock& clock) noexcept : clock_(clock) {}
  ~UdpBallSensor() override;
  UdpBallSensor(const UdpBallSensor&) = delete;
  UdpBallSensor& operator=(const UdpBallSensor&) = delete;

  // invalid_argument (bad address or config), io_error (socket/bind failed; errno in last_errno()).
  // Clears a trip (the explicit re-enable).
  Status open(const UdpBallSensorConfig& config) noexcept;
  void close() noexcept;
  [[nodiscard]] std::uint16_t port() const noexcept { return port_; }
  [[nodiscard]] int last_errno() const noexcept { return errno_; }

  Status read(BallObservation* out, std::size_t capacity, std::size_t& count) noexcept override;
  [[nodiscard]] std::uint64_t dropped() const noexcept override;
  [[nodiscard]] const UdpBallCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] bool tripped() const noexcept { return tripped_; }

 private:
  void accept(const std::uint8_t* p, std::size_t n, Nanoseconds now) noexcept;
  [[nodiscard]] bool from_camera(const void* source) const noexcept;
  Clock& clock_;
  UdpBallSensorConfig config_{};
  int fd_ = -1;
  int errno_ = 0;
  std::uint16_t port_ = 0;
  std::array<BallObservation, kUdpBallRing> ring_{};
  std::size_t head_ = 0, size_ = 0;
  bool have_last_ = false;
  std::uint32_t last_sequence_ = 0;
  Nanoseconds last_stamp_ = 0;
  bool have_last_position_ = false;
  Nanoseconds last_position_stamp_ = 0;
  double last_position_[3] = {0, 0, 0};
  std::uint32_t camera_ip_ = 0;  // network order; 0 with no camera configured
  bool tripped_ = false;
  Nanoseconds last_arrival_ = 0;
  Nanoseconds opened_at_ = 0;
  UdpBallCounters counters_{};
};

}  // namespace retro::hal
