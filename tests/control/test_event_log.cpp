// The controller's event log (retro/control/event_log.hpp): order, overflow accounting, the first fault
// kept through any overflow, bounded reads, and no allocation.
#include <gtest/gtest.h>

#include "retro/control/event_log.hpp"
#include "retro_test/allocation_counter.hpp"

namespace {

using retro::control::ControllerState;
using retro::control::EventLog;
using retro::control::FaultReason;
using retro::control::kEventLogCapacity;

TEST(EventLog, KeepsOrderCountsOverflowAndTheFirstFault) {
  EventLog<double> log;
  EXPECT_EQ(log.size(), 0);
  EXPECT_FALSE(log.has_fault());
  log.record(0.1, ControllerState::idle, ControllerState::tracking, FaultReason::none);
  log.record(0.2, ControllerState::tracking, ControllerState::planning, FaultReason::none);
  ASSERT_EQ(log.size(), 2);
  EXPECT_DOUBLE_EQ(log.at(0).t_s, 0.1);
  EXPECT_EQ(log.at(1).to, ControllerState::planning);
  log.record(0.3, ControllerState::planning, ControllerState::safe_stop, FaultReason::solver_failure);
  ASSERT_TRUE(log.has_fault());
  // Overflow: 3 + 2 * capacity entries; the ring keeps the newest, the first fault survives.
  const int extra = 2 * kEventLogCapacity;
  RETRO_EXPECT_NO_ALLOCATION(for (int i = 0; i < extra; ++i) log.record(1.0 + i, ControllerState::executing,
                                                                          ControllerState::adjusting, FaultReason::none));
  EXPECT_EQ(log.size(), kEventLogCapacity);
  EXPECT_EQ(log.total(), static_cast<std::uint64_t>(3 + extra));
  EXPECT_EQ(log.overwritten(), static_cast<std::uint64_t>(3 + extra - kEventLogCapacity));
  EXPECT_DOUBLE_EQ(log.at(0).t_s, 1.0 + extra - kEventLogCapacity);  // oldest held
  EXPECT_DOUBLE_EQ(log.at(kEventLogCapacity - 1).t_s, 1.0 + extra - 1);  // newest
  EXPECT_EQ(log.first_fault().fault, FaultReason::solver_failure);
  EXPECT_DOUBLE_EQ(log.first_fault().t_s, 0.3);
  // Out-of-range reads are clamped, never out of bounds.
  EXPECT_DOUBLE_EQ(log.at(-5).t_s, log.at(0).t_s);
  EXPECT_DOUBLE_EQ(log.at(1000).t_s, log.at(kEventLogCapacity - 1).t_s);
  log.clear();
  EXPECT_EQ(log.size(), 0);
  EXPECT_FALSE(log.has_fault());
}

}  // namespace
