/*
 * bgcode's decoder on the same emulated board, for the comparison in
 * crates/core/README.md: heatshrink (window 12, lookahead 4, static
 * allocation, the configuration of Prusa's bgcode G-code blocks) decoding
 * the G-code blocks of a .bgcode file, block by block, into a small output
 * buffer. MeatPack unpacking (the second stage) is not included. Input at
 * 0x21000100 (prepare.py's blocks.bin, loaded by QEMU), length at
 * 0x21000004, flags at 0x21000010 (1: no output; 2: report). Exit 0 when
 * every block decompressed to its size.
 */
#include <stddef.h>
#include <stdint.h>

#include "heatshrink_decoder.h"

#define REQ ((volatile const uint32_t *)0x21000000u)
#define IN ((const uint8_t *)0x21000100u)
#define TIMER0 ((volatile uint32_t *)0x40000000u)
#define PAINT 0x5AC3A55Cu

static int sh(int op, void *arg) {
  register int r0 __asm__("r0") = op;
  register void *r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
static size_t slen(const char *s) { size_t n = 0; while (s[n]) n++; return n; }
static int host_fd(int mode) { uint32_t a[3] = {(uint32_t)":tt", (uint32_t)mode, 3}; return sh(0x01, a); }
static int out_fd, err_fd;
static void host_write(int fd, const void *p, size_t n) {
  uint32_t a[3] = {(uint32_t)fd, (uint32_t)p, (uint32_t)n};
  if (n) sh(0x05, a);
}
static void eputs(const char *s) { host_write(err_fd, s, slen(s)); }
static void eput_u64(uint64_t v) {
  char b[24]; int i = 23; b[i] = 0;
  do { b[--i] = (char)('0' + v % 10); v /= 10; } while (v);
  eputs(&b[i]);
}
static void __attribute__((noreturn)) sh_exit(int ok) {
  sh(0x18, (void *)(ok ? 0x20026u : 0x20023u));
  for (;;) {}
}
static void __attribute__((noreturn)) fail(const char *m) { eputs("bgcode-heatshrink: error: "); eputs(m); eputs("\n"); sh_exit(0); }

extern uint32_t _ebss, _stack_top;
static void paint_stack(void) {
  uint32_t sp; __asm__ volatile("mov %0, sp" : "=r"(sp));
  for (uint32_t *p = &_ebss; (uint32_t)p < sp - 64; p++) *(volatile uint32_t *)p = PAINT;
}
static uint32_t stack_peak(void) {
  uint32_t *p = &_ebss;
  while (p < &_stack_top && *p == PAINT) p++;
  return (uint32_t)((uint8_t *)&_stack_top - (uint8_t *)p);
}
static uint32_t rd32(const uint8_t *p) { return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24; }

static heatshrink_decoder hsd;
static uint8_t out[96];

void *memcpy(void *d, const void *s, size_t n) { uint8_t *a = d; const uint8_t *b = s; while (n--) *a++ = *b++; return d; }
void *memset(void *d, int c, size_t n) { uint8_t *a = d; while (n--) *a++ = (uint8_t)c; return d; }

int main(void) {
  paint_stack();
  out_fd = host_fd(4); err_fd = host_fd(8);
  uint32_t len = REQ[1], flags = REQ[4];
  int quiet = flags & 1;
  TIMER0[2] = 0xFFFFFFFFu; TIMER0[1] = 0xFFFFFFFFu; TIMER0[0] = 1;
  uint32_t t0 = TIMER0[1];
  if (len < 4) fail("no input");
  uint32_t count = rd32(IN), at = 4;
  uint64_t total = 0;
  for (uint32_t b = 0; b < count; b++) {
    if (at + 8 > len) fail("truncated");
    uint32_t csize = rd32(IN + at), usize = rd32(IN + at + 4);
    at += 8;
    if (csize > len - at) fail("truncated");
    heatshrink_decoder_reset(&hsd);
    const uint8_t *p = IN + at;
    size_t left = csize, got = 0;
    for (;;) {
      if (left) {
        size_t n = 0;
        if (heatshrink_decoder_sink(&hsd, (uint8_t *)p, left, &n) < 0) fail("sink");
        p += n; left -= n;
      } else if (heatshrink_decoder_finish(&hsd) == HSDR_FINISH_DONE) {
        break;
      }
      HSD_poll_res r;
      do {
        size_t n = 0;
        r = heatshrink_decoder_poll(&hsd, out, sizeof out, &n);
        if (r < 0) fail("poll");
        got += n;
        if (!quiet) host_write(out_fd, out, n);
      } while (r == HSDR_POLL_MORE);
    }
    if (got != usize) fail("a block decompressed to another size");
    total += got;
    at += csize;
  }
  uint32_t ticks = t0 - TIMER0[1];
  if (flags & 2) {
    eputs("bgcode-heatshrink: decompressed="); eput_u64(total);
    eputs(" blocks="); eput_u64(count);
    eputs(" insns="); eput_u64((uint64_t)ticks * 40);
    eputs(" decoder_state="); eput_u64(sizeof hsd);
    eputs(" stack_peak="); eput_u64(stack_peak());
    eputs("\n");
  }
  sh_exit(1);
}
