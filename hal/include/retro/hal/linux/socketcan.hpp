#pragma once
// SocketCAN raw transport (classic CAN and CAN FD) on a named interface.
//
// Non-blocking; send() and receive() move at most kSocketCanBatch frames per system call (sendmmsg /
// recvmmsg) into preallocated arrays, so nothing allocates after open(). Kernel receive filters limit
// what reaches the socket; error frames are enabled (all classes) and arrive as frames with
// can_flag::error (decode with decode_error_frame). Receive timestamps are the kernel's
// (SO_TIMESTAMPNS, CLOCK_REALTIME ns); frames the kernel dropped because the socket queue overflowed
// are counted (SO_RXQ_OVFL) in kernel_drops().
#include <cstddef>
#include <cstdint>

#include "retro/hal/linux/can_transport.hpp"

struct mmsghdr;

namespace retro::hal {

inline constexpr std::size_t kSocketCanBatch = 64;
inline constexpr std::size_t kSocketCanMaxFilters = 16;

struct CanFilter {
  std::uint32_t id = 0;    // identifier to match (11 bit)
  std::uint32_t mask = 0;  // bits that must match; 0 matches everything
};

struct SocketCanConfig {
  const char* interface = "vcan0";
  bool fd = false;             // enable CAN FD frames (the interface MTU must be 72)
  bool error_frames = true;    // receive error frames (bus-off, error-passive, overflow, restarted)
  bool timestamps = true;      // kernel receive timestamps
  const CanFilter* filters = nullptr;  // nullptr: receive everything
  std::size_t filter_count = 0;        // <= kSocketCanMaxFilters
  bool receive_own = false;    // also receive our own transmitted frames (CAN_RAW_RECV_OWN_MSGS)
};

class SocketCan final : public CanTransport {
 public:
  SocketCan() noexcept;
  ~SocketCan() override;
  SocketCan(const SocketCan&) = delete;
  SocketCan& operator=(const SocketCan&) = delete;

  // Opens and binds. On failure the object stays closed and last_errno() holds errno.
  CanStatus open(const SocketCanConfig& config) noexcept;
  void close() noexcept;
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] int native_handle() const noexcept { return fd_; }
  [[nodiscard]] int last_errno() const noexcept { return errno_; }
  [[nodiscard]] std::uint64_t kernel_drops() const noexcept { return kernel_drops_; }
  [[nodiscard]] std::uint64_t frames_sent() const noexcept { return sent_; }
  [[nodiscard]] std::uint64_t frames_received() const noexcept { return received_; }

  CanStatus send(const CanFrame* frames, std::size_t n, std::size_t& sent) noexcept override;
  CanStatus receive(CanFrame* out, std::size_t capacity, std::size_t& count) noexcept override;
  // Waits up to timeout_ns for a frame to be readable (poll). ok: readable; would_block: timeout.
  CanStatus wait_readable(std::int64_t timeout_ns) noexcept;

 private:
  struct Buffers;
  CanStatus fail(CanStatus s, int err) noexcept;
  int fd_ = -1;
  int errno_ = 0;
  bool fd_frames_ = false;
  std::uint32_t last_drop_counter_ = 0;
  std::uint64_t kernel_drops_ = 0;
  std::uint64_t sent_ = 0;
  std::uint64_t received_ = 0;
  Buffers* buffers_ = nullptr;  // allocated in the constructor, never after open()
};

}  // namespace retro::hal
