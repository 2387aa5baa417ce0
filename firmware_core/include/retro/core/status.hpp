#pragma once
// Status codes instead of exceptions.
//
// Why: firmware_core builds with -fno-exceptions and runs inside 1 kHz loops. Every fallible function
// returns a small enum (one enum per module, declared next to it) and leaves its outputs in a documented
// safe state on failure. Each module provides `const char* to_string(ModuleStatus)` so that host tools
// can print it; the core never prints.
#include <type_traits>

namespace retro {

// A value plus the status that produced it, for functions whose natural output is a single value.
// The value is always initialised (to the documented safe value on failure), never garbage.
template <typename StatusEnum, typename T>
struct Result {
  static_assert(std::is_enum_v<StatusEnum>, "Result needs a status enum");
  StatusEnum status;
  T value;
  [[nodiscard]] constexpr bool ok() const noexcept { return status == StatusEnum{}; }
};

}  // namespace retro
