#include "retro/sim/lockstep_clock.hpp"

namespace retro::sim {

using retro::hal::Nanoseconds;
using retro::hal::Status;

Status LockstepClock::sleep_until(Nanoseconds deadline) noexcept {
  if (deadline < now_) return Status::overrun;
  if (advancer_) {
    try {
      return advancer_(deadline);
    } catch (...) {
      return Status::io_error;
    }
  }
  now_ = deadline;
  return Status::ok;
}

bool LockstepClock::set_time(Nanoseconds t) noexcept {
  if (t < now_) return false;
  now_ = t;
  return true;
}

}  // namespace retro::sim
