// UDP ball-observation input. See udp_ball_sensor.hpp and ball_packet.hpp.
#include "retro/hal/linux/udp_ball_sensor.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>

#include "retro/hal/linux/ball_packet.hpp"

namespace retro::hal {

UdpBallSensor::~UdpBallSensor() { close(); }

void UdpBallSensor::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

Status UdpBallSensor::open(const UdpBallSensorConfig& c) noexcept {
  close();
  if (c.address == nullptr || !(c.bound_m > 0) || !std::isfinite(c.bound_m) || c.max_age <= 0 || c.max_future < 0 ||
      c.freshness <= 0)
    return Status::invalid_argument;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(c.port);
  if (inet_pton(AF_INET, c.address, &a.sin_addr) != 1) return Status::invalid_argument;
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    errno_ = errno;
    return Status::io_error;
  }
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0) {
    errno_ = errno;
    close();
    return Status::io_error;
  }
  socklen_t len = sizeof a;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  config_ = c;
  head_ = size_ = 0;
  have_last_ = false;
  counters_ = {};
  opened_at_ = clock_.now();
  last_arrival_ = 0;
  return Status::ok;
}

void UdpBallSensor::accept(const std::uint8_t* p, std::size_t n, Nanoseconds now) noexcept {
  ++counters_.received;
  BallPacket b{};
  switch (decode_ball_packet(p, n, b)) {
    case BallPacketStatus::ok: break;
    case BallPacketStatus::short_packet: ++counters_.short_packets; return;
    case BallPacketStatus::long_packet: ++counters_.long_packets; return;
    case BallPacketStatus::bad_checksum: ++counters_.bad_checksum; return;
    default: ++counters_.bad_header; return;
  }
  if (b.stamp_ns < now - config_.max_age || b.stamp_ns > now + config_.max_future) {
    ++counters_.stale;
    return;
  }
  if (have_last_ && static_cast<std::int32_t>(b.sequence - last_sequence_) <= 0) {
    ++counters_.out_of_order;
    return;
  }
  const double lim = config_.bound_m;
  if (b.valid && (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.z) || std::fabs(b.x) > lim ||
                  std::fabs(b.y) > lim || std::fabs(b.z) > lim)) {
    ++counters_.out_of_range;
    return;
  }
  have_last_ = true;
  last_sequence_ = b.sequence;
  last_arrival_ = now;
  ++counters_.accepted;
  BallObservation o{};
  o.stamp = b.stamp_ns;
  o.sequence = b.sequence;
  o.valid = b.valid;
  if (b.valid) o.position_m = Eigen::Vector3d(b.x, b.y, b.z);
  if (size_ == kUdpBallRing) {  // overwrite the oldest
    head_ = (head_ + 1) % kUdpBallRing;
    --size_;
    ++counters_.overflow;
  }
  ring_[(head_ + size_) % kUdpBallRing] = o;
  ++size_;
}

Status UdpBallSensor::read(BallObservation* out, std::size_t capacity, std::size_t& count) noexcept {
  count = 0;
  if (fd_ < 0) return Status::not_ready;
  const Nanoseconds now = clock_.now();
  std::uint8_t buf[kBallPacketSize + 16];
  Status status = Status::ok;
  for (std::size_t i = 0; i < kUdpBallBatch; ++i) {
    const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK) {
        errno_ = errno;
        status = Status::io_error;
      }
      break;
    }
    accept(buf, static_cast<std::size_t>(n), now);  // MSG_TRUNC: n is the real length, long ones rejected
  }
  // Newest `capacity` to the caller, oldest first; the rest were dropped.
  if (size_ > capacity) {
    counters_.overflow += size_ - capacity;
    head_ = (head_ + size_ - capacity) % kUdpBallRing;
    size_ = capacity;
  }
  for (; count < size_; ++count) out[count] = ring_[(head_ + count) % kUdpBallRing];
  head_ = size_ = 0;
  if (status != Status::ok) return status;
  if (count > 0) return Status::ok;
  const Nanoseconds since = now - (last_arrival_ != 0 ? last_arrival_ : opened_at_);
  return since > config_.freshness ? Status::stale : Status::no_data;
}

std::uint64_t UdpBallSensor::dropped() const noexcept {
  const UdpBallCounters& c = counters_;
  return c.short_packets + c.long_packets + c.bad_header + c.bad_checksum + c.stale + c.out_of_order +
         c.out_of_range + c.overflow;
}

}  // namespace retro::hal
