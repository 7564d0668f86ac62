/* Reset for the mps2-an386 C example: FPU on (the library is built for the
   hard-float ABI), .data copied, .bss zeroed, main. */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _stack_top;
int main(void);

void reset_handler(void) {
  *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20; /* CPACR: CP10, CP11 */
  __asm__ volatile("dsb\n isb");
  for (uint32_t *s = &_sidata, *d = &_sdata; d < &_edata;) *d++ = *s++;
  for (uint32_t *d = &_sbss; d < &_ebss;) *d++ = 0;
  main();
  for (;;) __asm__ volatile("bkpt 0");
}

static void fault(void) {
  static const char m[] = "c-decode: fault\n";
  register int r0 __asm__("r0") = 0x04; /* SYS_WRITE0 */
  register const void *r1 __asm__("r1") = m;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  r0 = 0x18; r1 = (void *)0x20023u;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  for (;;) {}
}

__attribute__((section(".vectors"), used))
static const void *const vectors[16] = {
  &_stack_top, reset_handler, fault, fault, fault, fault, fault,
};

/* The Rust library's objects name ARM's unwinding personality routines in
   their unwind tables; nothing unwinds here (panics call gcz_core_fatal),
   so these stand in for libgcc's unwinder. */
void __aeabi_unwind_cpp_pr0(void) {}
void __aeabi_unwind_cpp_pr1(void) {}
void __aeabi_unwind_cpp_pr2(void) {}
