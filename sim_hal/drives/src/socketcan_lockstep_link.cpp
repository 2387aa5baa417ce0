// Two SocketCAN sockets on one interface as the lockstep HIL bus. See socketcan_lockstep_link.hpp.
#include "retro/sim/drives/socketcan_lockstep_link.hpp"

namespace retro::sim {

SocketCanLockstepLink::SocketCanLockstepLink() noexcept {
  for (std::size_t i = 0; i < ends_.size(); ++i) {
    ends_[i].peer_ = &ends_[1 - i];
    ends_[i].tally_ = &tally_;
  }
}

hal::CanStatus SocketCanLockstepLink::open(const SocketCanLinkConfig& config) noexcept {
  close();
  hal::SocketCanConfig sc{};
  sc.interface = config.interface;
  sc.fd = config.fd;
  sc.error_frames = true;
  sc.timestamps = false;  // the lockstep clock is the time; kernel stamps would only cost
  sc.filters = nullptr;
  sc.receive_own = false;
  for (End& e : ends_) {
    const hal::CanStatus s = e.socket_.open(sc);
    if (s != hal::CanStatus::ok) {
      close();
      return s;
    }
    e.wait_timeout_ = config.wait_timeout;
    e.timeouts_ = 0;
  }
  tally_ = hal::WireTally{};
  return hal::CanStatus::ok;
}

void SocketCanLockstepLink::close() noexcept {
  for (End& e : ends_) e.socket_.close();
}

bool SocketCanLockstepLink::is_open() const noexcept { return ends_[0].socket_.is_open() && ends_[1].socket_.is_open(); }

std::uint64_t SocketCanLockstepLink::dropped() const noexcept {
  return ends_[0].socket_.kernel_drops() + ends_[1].socket_.kernel_drops();
}

hal::CanStatus SocketCanLockstepLink::End::send(const hal::CanFrame* frames, std::size_t n, std::size_t& sent) noexcept {
  const hal::CanStatus s = socket_.send(frames, n, sent);
  for (std::size_t i = 0; i < sent; ++i) tally_->add(frames[i]);
  return s;
}

hal::CanStatus SocketCanLockstepLink::End::receive(hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept {
  count = 0;
  // Bounded: each pass either reads frames (at most capacity in all) or waits once; a wait that times out
  // ends the receive.
  while (count < capacity) {
    std::size_t got = 0;
    const hal::CanStatus s = socket_.receive(out + count, capacity - count, got);
    count += got;
    if (s != hal::CanStatus::ok) return s;
    if (got > 0) continue;
    if (socket_.frames_received() >= peer_->socket_.frames_sent()) break;  // everything sent has arrived
    const hal::CanStatus w = socket_.wait_readable(wait_timeout_);
    if (w == hal::CanStatus::would_block) {
      ++timeouts_;
      break;
    }
    if (w != hal::CanStatus::ok) return w;
  }
  return hal::CanStatus::ok;
}

}  // namespace retro::sim
