#pragma once
// The bus between the CANopen master and the simulated drives of a lockstep HIL run (CanLockstepArm):
// the master's end, the drives' end, and what went over the wire between them. Two implementations:
//  * MemoryLockstepLink (here): the in-memory bus, no kernel needed (host tests, `retro sim --over-can`);
//  * SocketCanLockstepLink (socketcan_lockstep_link.hpp): two SocketCAN sockets on one interface (vcan0
//    in the test VM, `retro sim --can-interface`), so every frame passes the kernel's CAN stack.
// The lockstep needs one property of both: when one end receives, it gets every frame the other end has
// sent so far (the in-memory bus has it by construction; the socket link waits for it, bounded).
#include <cstdint>

#include "retro/hal/linux/bus_load.hpp"
#include "retro/hal/linux/can_transport.hpp"
#include "retro/sim/drives/memory_can_bus.hpp"

namespace retro::sim {

class CanLockstepLink {
 public:
  virtual ~CanLockstepLink() = default;
  [[nodiscard]] virtual hal::CanTransport& master_end() noexcept = 0;
  [[nodiscard]] virtual hal::CanTransport& drive_end() noexcept = 0;
  // Every frame either end sent (for the bus-load figures).
  [[nodiscard]] virtual const hal::WireTally& tally() const noexcept = 0;
  // Frames lost between the ends (a full queue, a kernel receive-queue overflow): 0 in a sound run.
  [[nodiscard]] virtual std::uint64_t dropped() const noexcept = 0;
  // Receives that gave up waiting for frames the other end had sent (socket link only): 0 in a sound run.
  [[nodiscard]] virtual std::uint64_t timeouts() const noexcept { return 0; }
};

class MemoryLockstepLink final : public CanLockstepLink {
 public:
  hal::CanTransport& master_end() noexcept override { return bus_.endpoint(0); }
  hal::CanTransport& drive_end() noexcept override { return bus_.endpoint(1); }
  const hal::WireTally& tally() const noexcept override { return bus_.tally(); }
  std::uint64_t dropped() const noexcept override {
    return bus_.endpoint(0).dropped() + bus_.endpoint(1).dropped();
  }
  [[nodiscard]] MemoryCanBus& bus() noexcept { return bus_; }

 private:
  MemoryCanBus bus_{};
};

}  // namespace retro::sim
