/* QEMU's mps2-an386 (Cortex-M4, AN386): ZBT SSRAM1 at 0x0 stands for the
   flash, ZBT SSRAM2/3 at 0x20000000 for the SRAM. The regions are cut to
   the sizes of a small STM32F4 board (STM32F405: 1 MiB flash, 128 KiB SRAM
   + 64 KiB CCM) so that what links here fits there. The .gcz file ("the SD
   card") is not linked: scripts/qemu-decode.sh loads it at 0x21000100 (the
   PSRAM) with QEMU's -device loader, its length and the request at
   0x21000000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}

/* The stack gets what static data and the heap arena leave of RAM (main.rs
   paints it and reports its high-water mark). */
