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
  if (c.address == nullptr || c.max_age <= 0 || c.max_future < 0 || c.freshness <= 0 || !(c.max_speed_mps > 0) ||
      !std::isfinite(c.max_speed_mps) || !(c.speed_jitter_m >= 0) || !std::isfinite(c.speed_jitter_m) ||
      c.speed_window < 0 || c.max_sequence_jump < 1 || c.flood_limit < 1)
    return Status::invalid_argument;
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(c.box_min_m[i]) || !std::isfinite(c.box_max_m[i]) || !(c.box_min_m[i] < c.box_max_m[i]))
      return Status::invalid_argument;
  in_addr camera{};
  if (c.camera_address != nullptr && inet_pton(AF_INET, c.camera_address, &camera) != 1) return Status::invalid_argument;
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
  have_last_position_ = false;
  camera_ip_ = c.camera_address != nullptr ? camera.s_addr : 0;
  tripped_ = false;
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
  bool resync = false;
  if (have_last_) {
    const std::uint32_t step = b.sequence - last_sequence_;
    const bool in_step = step >= 1 && step <= config_.max_sequence_jump;
    if (b.stamp_ns < last_stamp_ || (!in_step && b.stamp_ns == last_stamp_)) {
      ++counters_.out_of_order;
      return;
    }
    resync = !in_step;
  }
  const double pos[3] = {b.x, b.y, b.z};
  if (b.valid) {
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(pos[i]) || pos[i] < config_.box_min_m[i] || pos[i] > config_.box_max_m[i]) {
        ++counters_.out_of_range;
        return;
      }
    }
    const Nanoseconds dt = b.stamp_ns - last_position_stamp_;
    if (have_last_position_ && dt < config_.speed_window) {
      const double dx = pos[0] - last_position_[0], dy = pos[1] - last_position_[1], dz = pos[2] - last_position_[2];
      const double reach = config_.max_speed_mps * to_seconds(dt) + config_.speed_jitter_m;
      if (dx * dx + dy * dy + dz * dz > reach * reach) {
        ++counters_.implausible;
        return;
      }
    }
    have_last_position_ = true;
    last_position_stamp_ = b.stamp_ns;
    for (int i = 0; i < 3; ++i) last_position_[i] = pos[i];
  }
  if (resync) ++counters_.resyncs;
  have_last_ = true;
  last_sequence_ = b.sequence;
  last_stamp_ = b.stamp_ns;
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

bool UdpBallSensor::from_camera(const void* source) const noexcept {
  if (camera_ip_ == 0) return true;
  const auto* a = static_cast<const sockaddr_in*>(source);
  return a->sin_family == AF_INET && a->sin_addr.s_addr == camera_ip_ &&
         (config_.camera_port == 0 || ntohs(a->sin_port) == config_.camera_port);
}

Status UdpBallSensor::read(BallObservation* out, std::size_t capacity, std::size_t& count) noexcept {
  count = 0;
  if (fd_ < 0) return Status::not_ready;
  const Nanoseconds now = clock_.now();
  std::uint8_t buf[kBallPacketSize + 16];
  Status status = Status::ok;
  std::size_t datagrams = 0;
  for (std::size_t i = 0; i < kUdpBallBatch; ++i) {
    sockaddr_in source{};
    socklen_t source_len = sizeof source;
    const ssize_t n = ::recvfrom(fd_, buf, sizeof buf, MSG_DONTWAIT | MSG_TRUNC, reinterpret_cast<sockaddr*>(&source),
                                 &source_len);
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK) {
        errno_ = errno;
        status = Status::io_error;
      }
      break;
    }
    ++datagrams;
    if (tripped_) continue;  // drained and ignored until open()
    if (!from_camera(&source)) {
      ++counters_.received;
      ++counters_.foreign_source;
      continue;
    }
    accept(buf, static_cast<std::size_t>(n), now);  // MSG_TRUNC: n is the real length, long ones rejected
  }
  if (!tripped_ && datagrams > config_.flood_limit) {
    tripped_ = true;
    ++counters_.flood_trips;
  }
  if (tripped_) {
    head_ = size_ = 0;  // nothing from a flooded read reaches the controller
    return Status::io_error;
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
         c.out_of_range + c.overflow + c.foreign_source + c.implausible;
}

}  // namespace retro::hal
