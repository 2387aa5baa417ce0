#pragma once
// An in-memory CAN bus for host tests: every frame an endpoint sends is delivered to every other
// endpoint (like a real bus, and like SocketCAN without CAN_RAW_RECV_OWN_MSGS). Fixed ring buffers;
// a full ring drops the frame and counts it. Single-threaded use only. Counts what went over the "wire"
// (frames, payload bytes, and the bits of hal/linux/bus_load.hpp for base-id frames) for bus-load figures.
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/hal/linux/bus_load.hpp"
#include "retro/hal/linux/can_transport.hpp"

namespace retro::sim {

class MemoryCanBus {
 public:
  static constexpr std::size_t kEndpoints = 4;
  static constexpr std::size_t kQueue = 1024;

  class Endpoint final : public hal::CanTransport {
   public:
    hal::CanStatus send(const hal::CanFrame* frames, std::size_t n, std::size_t& sent) noexcept override {
      sent = 0;
      if (bus_->down_) return hal::CanStatus::interface_down;
      for (; sent < n; ++sent) {
        if (!hal::is_well_formed(frames[sent])) return hal::CanStatus::invalid_frame;
        bus_->deliver(index_, frames[sent]);
      }
      return hal::CanStatus::ok;
    }
    hal::CanStatus receive(hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept override {
      count = 0;
      while (count < capacity && head_ != tail_) {
        out[count++] = ring_[head_];
        head_ = (head_ + 1) % kQueue;
      }
      return hal::CanStatus::ok;
    }
    [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }

   private:
    friend class MemoryCanBus;
    void push(const hal::CanFrame& f) noexcept {
      const std::size_t next = (tail_ + 1) % kQueue;
      if (next == head_) {
        ++dropped_;
        return;
      }
      ring_[tail_] = f;
      tail_ = next;
    }
    MemoryCanBus* bus_ = nullptr;
    std::size_t index_ = 0;
    std::array<hal::CanFrame, kQueue> ring_{};
    std::size_t head_ = 0, tail_ = 0;
    std::uint64_t dropped_ = 0;
  };

  MemoryCanBus() noexcept {
    for (std::size_t i = 0; i < kEndpoints; ++i) {
      endpoints_[i].bus_ = this;
      endpoints_[i].index_ = i;
    }
  }
  Endpoint& endpoint(std::size_t i) noexcept { return endpoints_[i % kEndpoints]; }
  const Endpoint& endpoint(std::size_t i) const noexcept { return endpoints_[i % kEndpoints]; }
  // Simulates the interface going down (send fails with interface_down).
  void set_down(bool down) noexcept { down_ = down; }
  // Injects a frame as if a foreign node sent it (delivered to every endpoint).
  void inject(const hal::CanFrame& f) noexcept {
    for (auto& e : endpoints_) e.push(f);
  }
  [[nodiscard]] std::uint64_t frames() const noexcept { return tally_.frames; }
  // Everything sent so far: frames, payload bytes, wire bits (hal::WireTally::seconds for bus load).
  [[nodiscard]] const hal::WireTally& tally() const noexcept { return tally_; }

 private:
  void deliver(std::size_t from, const hal::CanFrame& f) noexcept {
    tally_.add(f);
    for (std::size_t i = 0; i < kEndpoints; ++i)
      if (i != from) endpoints_[i].push(f);
  }
  std::array<Endpoint, kEndpoints> endpoints_{};
  bool down_ = false;
  hal::WireTally tally_{};
};

}  // namespace retro::sim
