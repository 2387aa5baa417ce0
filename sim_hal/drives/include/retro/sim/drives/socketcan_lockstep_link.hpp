#pragma once
// The lockstep HIL bus over a real kernel CAN stack: two SocketCAN sockets on one interface, one for the
// CANopen master and one for the simulated drives (CanLockstepArm). A frame one socket sends reaches the
// other through the kernel (vcan's or the CAN core's local loopback), not through our code.
//
// Lockstep: the kernel delivers asynchronously (the loopback runs in the network softirq), but the HIL
// cycle needs, at each receive, every frame the other end has sent so far (the drives must see this
// period's SYNC; the master must see the TPDOs it answered). So an end's receive() first reads until its
// socket has received as many frames as the other end's socket has sent, waiting for readability with
// the configured timeout, then returns what it has. A timeout is counted and the receive returns what
// arrived: the master's own safety (missed SYNC windows, heartbeat loss) then reacts as on a real bus.
// Counting frames works because neither socket filters (every frame of the other end is for it), own
// frames are not looped back to the sender (CAN_RAW_RECV_OWN_MSGS off), and one interface keeps order.
// So the interface must carry these two ends only: a third sender (cansend, a real node) or error frames
// would count as received and could end a wait before the other end's frames are in.
//
// Single-threaded, as the lockstep runner. No allocation after open() (SocketCan's buffers are made in
// its constructor).
#include <array>
#include <cstdint>

#include "retro/hal/linux/socketcan.hpp"
#include "retro/sim/drives/can_lockstep_link.hpp"

namespace retro::sim {

struct SocketCanLinkConfig {
  const char* interface = "vcan0";
  bool fd = false;                              // CAN FD sockets (the interface MTU must be 72)
  hal::Nanoseconds wait_timeout = 1'000'000'000;  // per receive: how long to wait for the other end's frames
};

class SocketCanLockstepLink final : public CanLockstepLink {
 public:
  SocketCanLockstepLink() noexcept;
  SocketCanLockstepLink(const SocketCanLockstepLink&) = delete;
  SocketCanLockstepLink& operator=(const SocketCanLockstepLink&) = delete;

  // Opens both sockets (no filters, error frames on, no own frames). The SocketCan status of the first
  // that fails: no_such_interface (no vcan0: `ip link add dev vcan0 type vcan`), socket_failed (no CAN in
  // the kernel), fd_not_supported, ...; both are closed then.
  hal::CanStatus open(const SocketCanLinkConfig& config) noexcept;
  void close() noexcept;
  [[nodiscard]] bool is_open() const noexcept;

  hal::CanTransport& master_end() noexcept override { return ends_[0]; }
  hal::CanTransport& drive_end() noexcept override { return ends_[1]; }
  const hal::WireTally& tally() const noexcept override { return tally_; }
  // Kernel receive-queue overflows on either socket (SO_RXQ_OVFL).
  std::uint64_t dropped() const noexcept override;
  std::uint64_t timeouts() const noexcept override { return ends_[0].timeouts_ + ends_[1].timeouts_; }

 private:
  class End final : public hal::CanTransport {
   public:
    // Sends through the socket and tallies what the kernel accepted.
    hal::CanStatus send(const hal::CanFrame* frames, std::size_t n, std::size_t& sent) noexcept override;
    // Reads up to capacity frames; while fewer than the peer has sent have arrived, waits (bounded).
    hal::CanStatus receive(hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept override;

   private:
    friend class SocketCanLockstepLink;
    hal::SocketCan socket_;
    const End* peer_ = nullptr;
    hal::WireTally* tally_ = nullptr;
    hal::Nanoseconds wait_timeout_ = 0;
    std::uint64_t timeouts_ = 0;
  };
  std::array<End, 2> ends_{};  // [master, drives]
  hal::WireTally tally_{};
};

}  // namespace retro::sim
