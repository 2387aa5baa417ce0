/* Linker script for the bare-metal test image on QEMU's mps2-an500 (Cortex-M7).
 *
 * QEMU maps 4 MiB of SSRAM at 0x00000000 (loaded from the ELF, used here as flash) and 4 MiB at
 * 0x20000000. RAM is declared as 1 MiB on purpose: the image must fit a 1 MiB-RAM part (for example
 * an STM32H7), so a workspace that does not fit fails at link time, not in the field.
 * There is no heap: no `end`/`_end` symbol and no .heap section, so nothing can call _sbrk. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 2M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 1M
}

/* Main stack (MSP). Checked at run time with a painted watermark (startup.cpp). 64 KiB: the catching
   controller's worst static path at T = 20 (react -> export_plan -> fill_nominal) is 49 KiB (docs/embedded.md). */
__stack_size = 64K;

SECTIONS
{
  .isr_vector ORIGIN(FLASH) :
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
    . = ALIGN(8);
  } > FLASH

  /* Unwind tables may still come from libgcc/newlib objects; kept so the link is well-formed. */
  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  .data : ALIGN(8)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(8);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_limit = .;
    . = . + __stack_size;
    . = ALIGN(8);
    __stack_top = .;
  } > RAM

}
