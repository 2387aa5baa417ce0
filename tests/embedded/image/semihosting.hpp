#pragma once
// ARM semihosting (the debugger/emulator services QEMU provides with -semihosting-config enable=on):
// the image prints through SYS_WRITE0 and ends through SYS_EXIT, both requested with `bkpt 0xab`
// (Thumb state; r0 = operation, r1 = argument; ARM "Semihosting for AArch32 and AArch64", v2).
#include <cstdint>

namespace retro::embedded {

inline constexpr std::uint32_t kSysWrite0 = 0x04;              // r1 = NUL-terminated string
inline constexpr std::uint32_t kSysExit = 0x18;                // r1 = reason code (AArch32)
inline constexpr std::uint32_t kAdpStoppedApplicationExit = 0x20026;  // QEMU exits with status 0
inline constexpr std::uint32_t kAdpStoppedRunTimeError = 0x20023;     // QEMU exits with status 1

inline std::uint32_t semihosting_call(std::uint32_t operation, const void* argument) noexcept {
  register std::uint32_t r0 asm("r0") = operation;
  register const void* r1 asm("r1") = argument;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

inline void semihosting_write(const char* text) noexcept { semihosting_call(kSysWrite0, text); }

[[noreturn]] inline void semihosting_exit(bool success) noexcept {
  // AArch32 SYS_EXIT takes the reason code itself in r1 (not a pointer to a parameter block).
  semihosting_call(kSysExit,
                   reinterpret_cast<const void*>(success ? kAdpStoppedApplicationExit : kAdpStoppedRunTimeError));
  for (;;) {
  }
}

}  // namespace retro::embedded
