// Startup code for the bare-metal test image (Cortex-M7, QEMU mps2-an500): vector table, reset handler
// (FPU on, .data copied, .bss zeroed, stack painted, static constructors), fault handlers that report
// over semihosting, and the C library hooks the image needs. No CMSIS, no vendor code.
#include <cstddef>
#include <cstdint>

#include "semihosting.hpp"

extern "C" {
// Linker-script symbols (mps2_an500.ld).
extern std::uint32_t __stack_limit[];
extern std::uint32_t __stack_top[];
extern std::uint32_t __data_load[];
extern std::uint32_t __data_start[];
extern std::uint32_t __data_end[];
extern std::uint32_t __bss_start[];
extern std::uint32_t __bss_end[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();

int retro_image_main();
void Reset_Handler();
[[noreturn]] void retro_start();
void retro_fault_handler();
}

namespace {

constexpr std::uint32_t kStackPaint = 0xA5A5A5A5u;

using Handler = void (*)();
// The first word is the initial main stack pointer, the rest are exception handlers (ARMv7-M).
struct VectorTable {
  const void* initial_stack_pointer;
  Handler handlers[15];
};

}  // namespace

extern "C" __attribute__((section(".isr_vector"), used)) const VectorTable retro_vector_table = {
    __stack_top,
    {
        Reset_Handler,        // Reset
        retro_fault_handler,  // NMI
        retro_fault_handler,  // HardFault
        retro_fault_handler,  // MemManage
        retro_fault_handler,  // BusFault
        retro_fault_handler,  // UsageFault
        nullptr, nullptr, nullptr, nullptr,
        retro_fault_handler,  // SVCall
        retro_fault_handler,  // DebugMonitor
        nullptr,
        retro_fault_handler,  // PendSV
        retro_fault_handler,  // SysTick
    }};

// Naked so that no compiler-generated code (which may use FPU registers) runs before the FPU is on:
// CPACR (0xE000ED88) bits 20..23 grant full access to CP10/CP11, then barriers, then C++.
extern "C" __attribute__((naked, noreturn)) void Reset_Handler() {
  asm volatile(
      "ldr r0, =0xE000ED88\n"
      "ldr r1, [r0]\n"
      "orr r1, r1, #(0xF << 20)\n"
      "str r1, [r0]\n"
      "dsb\n"
      "isb\n"
      "b retro_start\n");
}

extern "C" [[noreturn]] void retro_start() {
  for (std::uint32_t *src = __data_load, *dst = __data_start; dst < __data_end;) *dst++ = *src++;
  for (std::uint32_t* dst = __bss_start; dst < __bss_end;) *dst++ = 0u;
  // Paint the stack below the current frame so the high-water mark can be measured afterwards.
  std::uint32_t* sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  for (volatile std::uint32_t* p = __stack_limit; p < sp - 16;) *p++ = kStackPaint;
  for (void (**ctor)() = __init_array_start; ctor < __init_array_end; ++ctor) (*ctor)();
  const int status = retro_image_main();
  retro::embedded::semihosting_exit(status == 0);
}

// Bytes of the main stack ever used, from the painted watermark (see retro_start).
extern "C" std::size_t retro_stack_high_water_bytes() {
  const std::uint32_t* p = __stack_limit;
  while (p < __stack_top && *p == kStackPaint) ++p;
  return static_cast<std::size_t>(reinterpret_cast<const char*>(__stack_top) - reinterpret_cast<const char*>(p));
}

extern "C" void retro_fault_handler() {
  retro::embedded::semihosting_write("FATAL: processor fault (HardFault/MemManage/BusFault/UsageFault)\n");
  retro::embedded::semihosting_exit(false);
}

// newlib's assert() calls __assert_func; this one reports over semihosting instead of pulling in stdio
// (and with it malloc). Eigen's assertions, including the EIGEN_NO_MALLOC check, end up here too.
extern "C" [[noreturn]] void __assert_func(const char* file, int line, const char* function, const char* expression) {
  (void)line;
  retro::embedded::semihosting_write("FATAL: assertion failed: ");
  retro::embedded::semihosting_write(expression != nullptr ? expression : "?");
  retro::embedded::semihosting_write(" in ");
  retro::embedded::semihosting_write(function != nullptr ? function : "?");
  retro::embedded::semihosting_write(" at ");
  retro::embedded::semihosting_write(file != nullptr ? file : "?");
  retro::embedded::semihosting_write("\n");
  retro::embedded::semihosting_exit(false);
}
