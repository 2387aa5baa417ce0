#pragma once
// SDO client and server transfer state machines (expedited and segmented, CiA 301 §7.2.4.3).
// Fixed buffers (kSdoMaxBytes), no allocation, no system calls: the caller moves frames and time.
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/hal/clock.hpp"
#include "retro/hal/linux/canopen.hpp"

namespace retro::hal::canopen {

inline constexpr std::size_t kSdoMaxBytes = 64;  // longest value either side transfers

enum class SdoResult : std::uint8_t {
  idle = 0,         // no transfer started
  in_progress,      // waiting for the next answer
  done,             // finished; for an upload, data()/size() hold the value
  aborted,          // the server aborted (abort_code()) or the client aborted on a protocol error
  timed_out,        // no answer within the timeout; an abort frame was queued to the server
};
[[nodiscard]] constexpr const char* to_string(SdoResult r) noexcept {
  switch (r) {
    case SdoResult::idle: return "idle";
    case SdoResult::in_progress: return "in_progress";
    case SdoResult::done: return "done";
    case SdoResult::aborted: return "aborted";
    case SdoResult::timed_out: return "timed_out";
  }
  return "unknown";
}

namespace detail {
// A frame that names its object (index, subindex): `request` from the client, else from the server.
[[nodiscard]] inline SdoFrame mux_frame(bool request, SdoCommand command, std::uint16_t index, std::uint8_t sub) noexcept {
  SdoFrame s{};
  s.request = request;
  s.command = command;
  s.index = index;
  s.subindex = sub;
  return s;
}
// The frame that aborts a transfer with a CiA 301 abort code.
inline bool encode_abort(std::uint8_t node, bool request, std::uint16_t index, std::uint8_t sub, std::uint32_t code,
                         CanFrame& out) noexcept {
  SdoFrame a = mux_frame(request, SdoCommand::abort, index, sub);
  a.abort_code = code;
  return encode_sdo(node, a, out) == CodecStatus::ok;
}
// A segment frame with its toggle bit and no data yet.
[[nodiscard]] inline SdoFrame segment_frame(bool request, SdoCommand command, bool toggle) noexcept {
  SdoFrame s{};
  s.request = request;
  s.command = command;
  s.toggle = toggle;
  return s;
}
// Puts the next at most 7 bytes of buffer[offset, size) into segment s; returns how many.
inline std::size_t fill_segment(const std::array<std::uint8_t, kSdoMaxBytes>& buffer, std::size_t offset,
                                std::size_t size, SdoFrame& s) noexcept {
  const std::size_t n = size - offset < 7 ? size - offset : 7;
  s.data_len = static_cast<std::uint8_t>(n);
  for (std::size_t i = 0; i < n; ++i) s.data[i] = buffer[offset + i];
  return n;
}
// Appends a received segment's data to buffer[0, size). False, and nothing appended, when the value would
// exceed kSdoMaxBytes (the caller aborts with out_of_memory).
inline bool append_segment(const SdoFrame& s, std::array<std::uint8_t, kSdoMaxBytes>& buffer, std::size_t& size) noexcept {
  if (size + s.data_len > kSdoMaxBytes) return false;
  for (std::size_t i = 0; i < s.data_len; ++i) buffer[size + i] = s.data[i];
  size += s.data_len;
  return true;
}
}  // namespace detail

// One client transfer at a time to one server node.
//   start_download()/start_upload() -> frame to send in `out`; then for every frame received from
//   the server call on_frame(); when it returns true, send `out`. poll(now) handles the timeout.
class SdoClient {
 public:
  // Fails (returns false, state unchanged): a transfer in progress, node invalid, n > kSdoMaxBytes or 0.
  bool start_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub, const std::uint8_t* bytes,
                      std::size_t n, Nanoseconds now, Nanoseconds timeout, CanFrame& out) noexcept {
    if (result_ == SdoResult::in_progress || !valid_node(node) || n == 0 || n > kSdoMaxBytes) return false;
    begin(node, index, sub, now, timeout);
    download_ = true;
    for (std::size_t i = 0; i < n; ++i) buffer_[i] = bytes[i];
    size_ = n;
    SdoFrame s = detail::mux_frame(true, SdoCommand::download_initiate, index, sub);
    s.size_indicated = true;
    if (n <= 4) {
      s.expedited = true;
      s.data_len = static_cast<std::uint8_t>(n);
      for (std::size_t i = 0; i < n; ++i) s.data[i] = bytes[i];
    } else {
      s.size = static_cast<std::uint32_t>(n);
    }
    return encode_sdo(node, s, out) == CodecStatus::ok;
  }
  bool start_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub, Nanoseconds now, Nanoseconds timeout,
                    CanFrame& out) noexcept {
    if (result_ == SdoResult::in_progress || !valid_node(node)) return false;
    begin(node, index, sub, now, timeout);
    download_ = false;
    return encode_sdo(node, detail::mux_frame(true, SdoCommand::upload_initiate, index, sub), out) == CodecStatus::ok;
  }

  // Feeds one received frame. Frames not from our server's SDO-tx COB-ID are ignored (false).
  // Returns true when `out` holds the next request to send (a segment or an abort).
  bool on_frame(const CanFrame& f, Nanoseconds now, CanFrame& out) noexcept {
    if (result_ != SdoResult::in_progress) return false;
    const FrameClass c = classify(f);
    if (c.kind != FrameKind::sdo_tx || c.node != node_) return false;
    std::uint8_t node = 0;
    SdoFrame s{};
    if (decode_sdo(f, node, s) != CodecStatus::ok) return fail(sdo_abort::invalid_command, out);
    deadline_ = now + timeout_;
    if (s.command == SdoCommand::abort) {
      abort_code_ = s.abort_code;
      result_ = SdoResult::aborted;
      return false;
    }
    if (download_) return on_download_answer(s, out);
    return on_upload_answer(s, out);
  }

  // Call once per cycle. On timeout queues an abort frame in `out` and returns true.
  bool poll(Nanoseconds now, CanFrame& out) noexcept {
    if (result_ != SdoResult::in_progress || now < deadline_) return false;
    fail(sdo_abort::timeout, out);
    result_ = SdoResult::timed_out;
    return true;
  }

  void reset() noexcept { *this = SdoClient{}; }
  [[nodiscard]] SdoResult result() const noexcept { return result_; }
  [[nodiscard]] std::uint32_t abort_code() const noexcept { return abort_code_; }
  [[nodiscard]] const std::uint8_t* data() const noexcept { return buffer_.data(); }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] std::uint16_t index() const noexcept { return index_; }
  [[nodiscard]] std::uint8_t subindex() const noexcept { return sub_; }

 private:
  void begin(std::uint8_t node, std::uint16_t index, std::uint8_t sub, Nanoseconds now, Nanoseconds timeout) noexcept {
    node_ = node;
    index_ = index;
    sub_ = sub;
    timeout_ = timeout;
    deadline_ = now + timeout;
    offset_ = 0;
    size_ = 0;
    sent_ = 0;
    expected_ = 0;
    toggle_ = false;
    segmented_upload_ = false;
    abort_code_ = 0;
    result_ = SdoResult::in_progress;
  }
  bool fail(std::uint32_t code, CanFrame& out) noexcept {
    abort_code_ = code;
    result_ = SdoResult::aborted;
    return detail::encode_abort(node_, true, index_, sub_, code, out);
  }
  bool next_download_segment(CanFrame& out) noexcept {
    SdoFrame s = detail::segment_frame(true, SdoCommand::download_segment, toggle_);
    const std::size_t n = detail::fill_segment(buffer_, offset_, size_, s);
    s.last = offset_ + n == size_;
    sent_ = n;
    return encode_sdo(node_, s, out) == CodecStatus::ok;
  }
  bool on_download_answer(const SdoFrame& s, CanFrame& out) noexcept {
    if (offset_ == 0 && sent_ == 0) {  // waiting for the initiate answer
      if (s.command != SdoCommand::download_initiate || s.index != index_ || s.subindex != sub_)
        return fail(sdo_abort::invalid_command, out);
      if (size_ <= 4) {
        result_ = SdoResult::done;
        return false;
      }
      return next_download_segment(out);
    }
    if (s.command != SdoCommand::download_segment) return fail(sdo_abort::invalid_command, out);
    if (s.toggle != toggle_) return fail(sdo_abort::toggle_bit, out);
    offset_ += sent_;
    toggle_ = !toggle_;
    if (offset_ >= size_) {
      result_ = SdoResult::done;
      return false;
    }
    return next_download_segment(out);
  }
  bool on_upload_answer(const SdoFrame& s, CanFrame& out) noexcept {
    if (!segmented_upload_) {
      if (s.command != SdoCommand::upload_initiate || s.index != index_ || s.subindex != sub_)
        return fail(sdo_abort::invalid_command, out);
      if (s.expedited) {
        for (std::size_t i = 0; i < s.data_len; ++i) buffer_[i] = s.data[i];
        size_ = s.data_len;
        result_ = SdoResult::done;
        return false;
      }
      if (s.size_indicated && s.size > kSdoMaxBytes) return fail(sdo_abort::out_of_memory, out);
      expected_ = s.size_indicated ? s.size : 0;
      segmented_upload_ = true;
      return request_upload_segment(out);
    }
    if (s.command != SdoCommand::upload_segment) return fail(sdo_abort::invalid_command, out);
    if (s.toggle != toggle_) return fail(sdo_abort::toggle_bit, out);
    if (!detail::append_segment(s, buffer_, size_)) return fail(sdo_abort::out_of_memory, out);
    toggle_ = !toggle_;
    if (s.last) {
      segmented_upload_ = false;
      if (expected_ != 0 && size_ != expected_) return fail(sdo_abort::length_mismatch, out);
      result_ = SdoResult::done;
      return false;
    }
    return request_upload_segment(out);
  }
  bool request_upload_segment(CanFrame& out) noexcept {
    return encode_sdo(node_, detail::segment_frame(true, SdoCommand::upload_segment, toggle_), out) == CodecStatus::ok;
  }

  std::array<std::uint8_t, kSdoMaxBytes> buffer_{};
  std::size_t size_ = 0;
  std::size_t offset_ = 0;
  std::size_t sent_ = 0;
  std::size_t expected_ = 0;
  Nanoseconds deadline_ = 0;
  Nanoseconds timeout_ = 0;
  std::uint32_t abort_code_ = 0;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  std::uint8_t node_ = 0;
  bool download_ = false;
  bool toggle_ = false;
  bool segmented_upload_ = false;
  SdoResult result_ = SdoResult::idle;
};

// The object dictionary a server exposes. Return 0 on success or a CiA 301 abort code.
class ObjectDictionary {
 public:
  virtual ~ObjectDictionary() = default;
  // Copy the value into out[0..capacity) and set size. Abort codes: no_object, no_subindex, write_only.
  virtual std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t capacity,
                             std::size_t& size) noexcept = 0;
  // Abort codes: no_object, no_subindex, read_only, length_mismatch, value_range, device_state.
  virtual std::uint32_t write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* in,
                              std::size_t size) noexcept = 0;
};

// SDO server for one node: answers requests against an ObjectDictionary.
class SdoServer {
 public:
  // Handles a client request frame addressed to `node`; returns true when `out` holds the answer.
  bool on_frame(std::uint8_t node, const CanFrame& f, ObjectDictionary& od, CanFrame& out) noexcept {
    const FrameClass c = classify(f);
    if (c.kind != FrameKind::sdo_rx || c.node != node) return false;
    node_ = node;
    std::uint8_t n = 0;
    SdoFrame s{};
    if (decode_sdo(f, n, s) != CodecStatus::ok) return abort(sdo_abort::invalid_command, out);
    switch (s.command) {
      case SdoCommand::abort: state_ = State::idle; return false;
      case SdoCommand::download_initiate: {
        index_ = s.index;
        sub_ = s.subindex;
        if (s.expedited) {
          state_ = State::idle;
          const std::uint32_t code = od.write(s.index, s.subindex, s.data.data(), s.data_len);
          if (code != 0) return abort(code, out);
          return answer_mux(SdoCommand::download_initiate, out);
        }
        if (s.size_indicated && s.size > kSdoMaxBytes) return abort(sdo_abort::out_of_memory, out);
        expected_ = s.size_indicated ? s.size : 0;
        size_ = 0;
        toggle_ = false;
        state_ = State::downloading;
        return answer_mux(SdoCommand::download_initiate, out);
      }
      case SdoCommand::download_segment: {
        if (state_ != State::downloading) return abort(sdo_abort::invalid_command, out);
        if (s.toggle != toggle_) return abort(sdo_abort::toggle_bit, out);
        if (!detail::append_segment(s, buffer_, size_)) return abort(sdo_abort::out_of_memory, out);
        const SdoFrame a = detail::segment_frame(false, SdoCommand::download_segment, toggle_);
        toggle_ = !toggle_;
        if (s.last) {
          state_ = State::idle;
          if (expected_ != 0 && size_ != expected_) return abort(sdo_abort::length_mismatch, out);
          const std::uint32_t code = od.write(index_, sub_, buffer_.data(), size_);
          if (code != 0) return abort(code, out);
        }
        return encode_sdo(node_, a, out) == CodecStatus::ok;
      }
      case SdoCommand::upload_initiate: {
        index_ = s.index;
        sub_ = s.subindex;
        state_ = State::idle;
        const std::uint32_t code = od.read(s.index, s.subindex, buffer_.data(), buffer_.size(), size_);
        if (code != 0) return abort(code, out);
        SdoFrame a = detail::mux_frame(false, SdoCommand::upload_initiate, index_, sub_);
        a.size_indicated = true;
        if (size_ <= 4 && size_ > 0) {
          a.expedited = true;
          a.data_len = static_cast<std::uint8_t>(size_);
          for (std::size_t i = 0; i < size_; ++i) a.data[i] = buffer_[i];
        } else {
          a.size = static_cast<std::uint32_t>(size_);
          offset_ = 0;
          toggle_ = false;
          state_ = State::uploading;
        }
        return encode_sdo(node_, a, out) == CodecStatus::ok;
      }
      case SdoCommand::upload_segment: {
        if (state_ != State::uploading) return abort(sdo_abort::invalid_command, out);
        if (s.toggle != toggle_) return abort(sdo_abort::toggle_bit, out);
        SdoFrame a = detail::segment_frame(false, SdoCommand::upload_segment, toggle_);
        toggle_ = !toggle_;
        offset_ += detail::fill_segment(buffer_, offset_, size_, a);
        a.last = offset_ >= size_;
        if (a.last) state_ = State::idle;
        return encode_sdo(node_, a, out) == CodecStatus::ok;
      }
      case SdoCommand::block: break;
    }
    return abort(sdo_abort::invalid_command, out);
  }

 private:
  enum class State : std::uint8_t { idle, downloading, uploading };
  bool answer_mux(SdoCommand cmd, CanFrame& out) noexcept {
    return encode_sdo(node_, detail::mux_frame(false, cmd, index_, sub_), out) == CodecStatus::ok;
  }
  bool abort(std::uint32_t code, CanFrame& out) noexcept {
    state_ = State::idle;
    return detail::encode_abort(node_, false, index_, sub_, code, out);
  }
  std::array<std::uint8_t, kSdoMaxBytes> buffer_{};
  std::size_t size_ = 0;
  std::size_t offset_ = 0;
  std::size_t expected_ = 0;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  std::uint8_t node_ = 0;
  bool toggle_ = false;
  State state_ = State::idle;
};

}  // namespace retro::hal::canopen
