// SocketCAN raw transport. See socketcan.hpp.
#include "retro/hal/linux/socketcan.hpp"

#include <cerrno>
#include <cstring>
#include <ctime>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

namespace retro::hal {

static_assert(can_error_class::tx_timeout == CAN_ERR_TX_TIMEOUT);
static_assert(can_error_class::lost_arbitration == CAN_ERR_LOSTARB);
static_assert(can_error_class::controller == CAN_ERR_CRTL);
static_assert(can_error_class::protocol == CAN_ERR_PROT);
static_assert(can_error_class::transceiver == CAN_ERR_TRX);
static_assert(can_error_class::no_ack == CAN_ERR_ACK);
static_assert(can_error_class::bus_off == CAN_ERR_BUSOFF);
static_assert(can_error_class::bus_error == CAN_ERR_BUSERROR);
static_assert(can_error_class::restarted == CAN_ERR_RESTARTED);
static_assert(can_error_controller::rx_overflow == CAN_ERR_CRTL_RX_OVERFLOW);
static_assert(can_error_controller::tx_overflow == CAN_ERR_CRTL_TX_OVERFLOW);
static_assert(can_error_controller::rx_passive == CAN_ERR_CRTL_RX_PASSIVE);
static_assert(can_error_controller::tx_passive == CAN_ERR_CRTL_TX_PASSIVE);
static_assert(can_error_controller::active == CAN_ERR_CRTL_ACTIVE);
static_assert(kCanFdMaxData == CANFD_MAX_DLEN);

namespace {
constexpr std::size_t kControlBytes = CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(std::uint32_t)) + 64;
}

struct SocketCan::Buffers {
  canfd_frame frames[kSocketCanBatch];
  iovec iov[kSocketCanBatch];
  mmsghdr msgs[kSocketCanBatch];
  alignas(cmsghdr) unsigned char control[kSocketCanBatch][kControlBytes];
};

SocketCan::SocketCan() noexcept : buffers_(new (std::nothrow) Buffers{}) {}
SocketCan::~SocketCan() {
  close();
  delete buffers_;
}

CanStatus SocketCan::fail(CanStatus s, int err) noexcept {
  errno_ = err;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  return s;
}

void SocketCan::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

CanStatus SocketCan::open(const SocketCanConfig& c) noexcept {
  close();
  if (buffers_ == nullptr) return fail(CanStatus::io_error, ENOMEM);
  if (c.interface == nullptr || std::strlen(c.interface) >= IFNAMSIZ || c.filter_count > kSocketCanMaxFilters ||
      (c.filter_count > 0 && c.filters == nullptr))
    return fail(CanStatus::no_such_interface, EINVAL);
  const unsigned ifindex = if_nametoindex(c.interface);
  if (ifindex == 0) return fail(CanStatus::no_such_interface, errno);
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) return fail(CanStatus::socket_failed, errno);
  fd_frames_ = c.fd;
  if (c.fd) {
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, c.interface, IFNAMSIZ - 1);
    if (::ioctl(fd_, SIOCGIFMTU, &ifr) < 0) return fail(CanStatus::io_error, errno);
    if (ifr.ifr_mtu != CANFD_MTU) return fail(CanStatus::fd_not_supported, EINVAL);
    const int on = 1;
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) < 0)
      return fail(CanStatus::fd_not_supported, errno);
  }
  if (c.filter_count > 0) {
    can_filter f[kSocketCanMaxFilters];
    for (std::size_t i = 0; i < c.filter_count; ++i) {
      f[i].can_id = c.filters[i].id;
      f[i].can_mask = c.filters[i].mask | CAN_EFF_FLAG | CAN_RTR_FLAG;  // base frames, no RTR
    }
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, f, static_cast<socklen_t>(sizeof(can_filter) * c.filter_count)) < 0)
      return fail(CanStatus::option_failed, errno);
  }
  if (c.error_frames) {
    const can_err_mask_t mask = CAN_ERR_MASK;
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) < 0)
      return fail(CanStatus::option_failed, errno);
  }
  if (c.receive_own) {
    const int on = 1;
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on) < 0)
      return fail(CanStatus::option_failed, errno);
  }
  if (c.timestamps) {
    const int on = 1;
    if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0) return fail(CanStatus::option_failed, errno);
  }
  {
    const int on = 1;
    if (::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) < 0) return fail(CanStatus::option_failed, errno);
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(ifindex);
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) return fail(CanStatus::bind_failed, errno);
  last_drop_counter_ = 0;
  errno_ = 0;
  return CanStatus::ok;
}

CanStatus SocketCan::send(const CanFrame* frames, std::size_t n, std::size_t& sent) noexcept {
  sent = 0;
  if (fd_ < 0) return CanStatus::not_open;
  Buffers& b = *buffers_;
  CanStatus status = CanStatus::ok;
  while (sent < n) {
    std::size_t batch = 0;
    for (; batch < kSocketCanBatch && sent + batch < n; ++batch) {
      const CanFrame& f = frames[sent + batch];
      const bool fd = (f.flags & can_flag::fd) != 0;
      if (!is_well_formed(f) || (fd && !fd_frames_) || (f.flags & can_flag::error)) {
        status = CanStatus::invalid_frame;
        break;
      }
      canfd_frame& k = b.frames[batch];
      std::memset(&k, 0, sizeof k);
      k.can_id = f.id | ((f.flags & can_flag::extended) ? CAN_EFF_FLAG : 0u) | ((f.flags & can_flag::rtr) ? CAN_RTR_FLAG : 0u);
      k.len = f.len;
      if (fd) k.flags = static_cast<__u8>(((f.flags & can_flag::brs) ? CANFD_BRS : 0) | ((f.flags & can_flag::esi) ? CANFD_ESI : 0));
      std::memcpy(k.data, f.data.data(), f.len);
      b.iov[batch].iov_base = &k;
      b.iov[batch].iov_len = fd ? CANFD_MTU : CAN_MTU;
      std::memset(&b.msgs[batch], 0, sizeof(mmsghdr));
      b.msgs[batch].msg_hdr.msg_iov = &b.iov[batch];
      b.msgs[batch].msg_hdr.msg_iovlen = 1;
    }
    if (batch == 0) break;
    const int r = ::sendmmsg(fd_, b.msgs, static_cast<unsigned>(batch), MSG_DONTWAIT);
    if (r < 0) {
      errno_ = errno;
      if (errno_ == EAGAIN || errno_ == ENOBUFS) return CanStatus::would_block;
      if (errno_ == ENETDOWN) return CanStatus::interface_down;
      return CanStatus::io_error;
    }
    sent += static_cast<std::size_t>(r);
    sent_ += static_cast<std::uint64_t>(r);
    if (static_cast<std::size_t>(r) < batch) return CanStatus::would_block;
    if (status != CanStatus::ok) break;
  }
  return status;
}

CanStatus SocketCan::receive(CanFrame* out, std::size_t capacity, std::size_t& count) noexcept {
  count = 0;
  if (fd_ < 0) return CanStatus::not_open;
  Buffers& b = *buffers_;
  while (count < capacity) {
    const std::size_t want = capacity - count < kSocketCanBatch ? capacity - count : kSocketCanBatch;
    for (std::size_t i = 0; i < want; ++i) {
      b.iov[i].iov_base = &b.frames[i];
      b.iov[i].iov_len = sizeof(canfd_frame);
      std::memset(&b.msgs[i], 0, sizeof(mmsghdr));
      b.msgs[i].msg_hdr.msg_iov = &b.iov[i];
      b.msgs[i].msg_hdr.msg_iovlen = 1;
      b.msgs[i].msg_hdr.msg_control = b.control[i];
      b.msgs[i].msg_hdr.msg_controllen = kControlBytes;
    }
    const int r = ::recvmmsg(fd_, b.msgs, static_cast<unsigned>(want), MSG_DONTWAIT, nullptr);
    if (r < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return CanStatus::ok;
      errno_ = errno;
      return errno_ == ENETDOWN ? CanStatus::interface_down : CanStatus::io_error;
    }
    for (int i = 0; i < r; ++i) {
      const mmsghdr& m = b.msgs[i];
      const canfd_frame& k = b.frames[i];
      if (m.msg_len != CAN_MTU && m.msg_len != CANFD_MTU) continue;  // not a CAN frame: ignore
      CanFrame& f = out[count];
      f = CanFrame{};
      const bool fd = m.msg_len == CANFD_MTU;
      if (k.can_id & CAN_ERR_FLAG) {
        f.flags = can_flag::error;
        f.id = k.can_id & CAN_ERR_MASK;
      } else {
        f.flags = static_cast<std::uint8_t>(((k.can_id & CAN_EFF_FLAG) ? can_flag::extended : 0) |
                                            ((k.can_id & CAN_RTR_FLAG) ? can_flag::rtr : 0) | (fd ? can_flag::fd : 0));
        if (fd) {
          if (k.flags & CANFD_BRS) f.flags |= can_flag::brs;
          if (k.flags & CANFD_ESI) f.flags |= can_flag::esi;
        }
        f.id = k.can_id & ((k.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
      }
      f.len = k.len > (fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN) ? static_cast<std::uint8_t>(fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN) : k.len;
      std::memcpy(f.data.data(), k.data, f.len);
      for (cmsghdr* c = CMSG_FIRSTHDR(&m.msg_hdr); c != nullptr; c = CMSG_NXTHDR(const_cast<msghdr*>(&m.msg_hdr), c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SO_TIMESTAMPNS) {
          timespec ts{};
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          f.stamp = static_cast<Nanoseconds>(ts.tv_sec) * kNanosecondsPerSecond + ts.tv_nsec;
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          std::uint32_t drops = 0;
          std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
          kernel_drops_ += drops - last_drop_counter_;  // the kernel counter wraps at 2^32
          last_drop_counter_ = drops;
        }
      }
      ++count;
      ++received_;
    }
    if (static_cast<std::size_t>(r) < want) break;
  }
  return CanStatus::ok;
}

CanStatus SocketCan::wait_readable(std::int64_t timeout_ns) noexcept {
  if (fd_ < 0) return CanStatus::not_open;
  pollfd p{fd_, POLLIN, 0};
  const timespec ts{static_cast<time_t>(timeout_ns / kNanosecondsPerSecond), static_cast<long>(timeout_ns % kNanosecondsPerSecond)};
  const int r = ::ppoll(&p, 1, &ts, nullptr);
  if (r < 0) {
    errno_ = errno;
    return CanStatus::io_error;
  }
  return r > 0 ? CanStatus::ok : CanStatus::would_block;
}

}  // namespace retro::hal
