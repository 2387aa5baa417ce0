#pragma once
// The controller's event log: every state transition (and the fault that caused it) with its tick time,
// in a fixed ring so that the firmware can keep it without a heap and a host can print it after a run.
//
// Why a ring and a total: the log must never block or grow inside the 1 kHz tick. When more than
// kEventLogCapacity transitions happen (a long run with many adjustments) the oldest are overwritten;
// `total()` keeps counting, so `overwritten()` says exactly how many were lost rather than hiding it.
// Faults are also kept apart (`first_fault()`), so the reason of a safe stop survives any overflow.
#include <cstdint>

#include "retro/control/controller_types.hpp"

namespace retro::control {

inline constexpr int kEventLogCapacity = 64;

template <typename Scalar>
struct ControllerEvent {
  Scalar t_s = Scalar(0);                        // s, the tick's time (TickInput::now_s)
  ControllerState from = ControllerState::idle;
  ControllerState to = ControllerState::idle;
  FaultReason fault = FaultReason::none;         // the fault in force after the transition
};

template <typename Scalar>
class EventLog {
 public:
  void clear() noexcept {
    total_ = 0;
    has_fault_ = false;
    first_fault_ = ControllerEvent<Scalar>{};
  }

  // Record one transition. Never fails; overwrites the oldest entry when full.
  void record(Scalar t_s, ControllerState from, ControllerState to, FaultReason fault) noexcept {
    ControllerEvent<Scalar>& e = entries_[static_cast<std::uint32_t>(total_ % kEventLogCapacity)];
    e.t_s = t_s;
    e.from = from;
    e.to = to;
    e.fault = fault;
    ++total_;
    if (fault != FaultReason::none && !has_fault_) {
      has_fault_ = true;
      first_fault_ = e;
    }
  }

  // Entries held (at most kEventLogCapacity).
  [[nodiscard]] int size() const noexcept {
    return total_ < kEventLogCapacity ? static_cast<int>(total_) : kEventLogCapacity;
  }
  [[nodiscard]] std::uint64_t total() const noexcept { return total_; }
  [[nodiscard]] std::uint64_t overwritten() const noexcept {
    return total_ > kEventLogCapacity ? total_ - kEventLogCapacity : 0;
  }
  // i-th held entry, oldest first; i outside [0, size()) is clamped (never reads out of bounds).
  [[nodiscard]] const ControllerEvent<Scalar>& at(int i) const noexcept {
    const int n = size();
    const int j = i < 0 ? 0 : (i >= n ? (n > 0 ? n - 1 : 0) : i);
    const std::uint64_t first = total_ - static_cast<std::uint64_t>(n);
    return entries_[static_cast<std::uint32_t>((first + static_cast<std::uint64_t>(j)) % kEventLogCapacity)];
  }
  // The first transition that carried a fault (valid when has_fault()).
  [[nodiscard]] bool has_fault() const noexcept { return has_fault_; }
  [[nodiscard]] const ControllerEvent<Scalar>& first_fault() const noexcept { return first_fault_; }

 private:
  ControllerEvent<Scalar> entries_[kEventLogCapacity]{};
  std::uint64_t total_ = 0;
  bool has_fault_ = false;
  ControllerEvent<Scalar> first_fault_{};
};

}  // namespace retro::control
