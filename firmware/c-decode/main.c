/*
 * A C firmware decoding a .gcz with gcz-core's C ABI (libgcz_core_capi.a,
 * include/gcz_core.h) on QEMU's mps2-an386, the way a card reader would:
 * the file is read through a read-at callback from a memory region that
 * stands for the SD card, line by line (or byte by byte) into a small
 * buffer, written to the host's stdout through semihosting. The request
 * words are those of firmware/qemu-decode (scripts/qemu-decode.sh writes
 * them):
 *   0x21000000 "GCZQ", 0x21000004 file length, 0x21000008 mode,
 *   0x2100000c argument, 0x21000010 flags (1 quiet, 2 report, 4 getc),
 *   0x21000100 the file.
 * Modes: 0 the whole file; 1 from layer ARG; 3 from decoded byte ARG;
 * 4 from line ARG; 5 "power loss" after ARG lines: gcz_core_tell, then
 * gcz_core_seek_offset to the saved offset and on to the end (the output
 * is the whole file again); 6 the same through gcz_core_seek_line.
 * Exit status 0 when everything was decoded and checked, 1 on any error.
 */
#include <stddef.h>
#include <stdint.h>

#include "gcz_core.h"

#define REQ ((volatile const uint32_t *)0x21000000u)
#define CARD ((const uint8_t *)0x21000100u)
#define CARD_MAX (15u << 20)
#define TIMER0 ((volatile uint32_t *)0x40000000u)
#define PAINT 0x5AC3A55Cu

/* ---- semihosting */
static int sh(int op, void *arg) {
  register int r0 __asm__("r0") = op;
  register void *r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
static size_t slen(const char *s) { size_t n = 0; while (s[n]) n++; return n; }
static int host_fd(int mode) {
  uint32_t a[3] = {(uint32_t)":tt", (uint32_t)mode, 3};
  return sh(0x01, a);
}
static int out_fd = -1, err_fd = -1;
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
  for (;;) __asm__ volatile("bkpt 0");
}

/* ---- output in pieces of 1 KiB */
static uint8_t obuf[1024];
static size_t olen;
static int quiet;
static uint64_t out_bytes;
static void flush(void) { host_write(out_fd, obuf, olen); olen = 0; }
static void put(const uint8_t *p, size_t n) {
  out_bytes += n;
  if (quiet) return;
  while (n) {
    size_t k = sizeof obuf - olen < n ? sizeof obuf - olen : n;
    for (size_t i = 0; i < k; i++) obuf[olen + i] = p[i];
    olen += k; p += k; n -= k;
    if (olen == sizeof obuf) flush();
  }
}

/* ---- the card and the decoder's memory */
static uint32_t card_len, card_reads;
static int card_read_at(void *ctx, uint64_t offset, uint8_t *buf, size_t len) {
  (void)ctx;
  if (offset > card_len || len > card_len - offset) return -1;
  for (size_t i = 0; i < len; i++) buf[i] = CARD[offset + i];
  card_reads++;
  return 0;
}
static uint8_t arena[GCZ_CORE_ARENA_SIZE] __attribute__((aligned(GCZ_CORE_ARENA_ALIGN)));

void gcz_core_fatal(const char *msg) {
  flush();
  eputs("c-decode: fatal: "); eputs(msg); eputs("\n");
  sh_exit(0);
}

static void __attribute__((noreturn)) fail(const char *what, gcz_core *d, int rc) {
  flush();
  eputs("c-decode: error: "); eputs(what); eputs(": ");
  eputs(d && *gcz_core_message(d) ? gcz_core_message(d) : gcz_core_strerror(rc));
  eputs("\n");
  sh_exit(0);
}

/* ---- the stack's high-water mark */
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

/* Decodes from the current position to the end (or `max_lines` lines). */
static int pump(gcz_core *d, int use_getc, uint64_t max_lines) {
  uint64_t lines = 0;
  if (use_getc) {
    int c;
    while (lines < max_lines && (c = gcz_core_getc(d)) >= 0) {
      uint8_t b = (uint8_t)c; put(&b, 1); lines += b == '\n';
    }
    if (lines < max_lines && c != GCZ_CORE_EOF) fail("getc", d, c);
    return 0;
  }
  uint8_t line[96]; /* lines longer than this come in pieces */
  size_t n;
  int rc = GCZ_CORE_LINE;
  while (lines < max_lines && (rc = gcz_core_next_line(d, line, sizeof line, &n)) > 0) {
    put(line, n); lines += rc == GCZ_CORE_LINE;
  }
  if (rc < 0) fail("next line", d, rc);
  return 0;
}

int main(void) {
  paint_stack();
  out_fd = host_fd(4); err_fd = host_fd(8);
  if (REQ[0] != 0x515a4347u) fail("request", 0, GCZ_CORE_E_ARG);
  card_len = REQ[1];
  uint32_t mode = REQ[2], arg = REQ[3], flags = REQ[4];
  if (card_len > CARD_MAX) fail("request", 0, GCZ_CORE_E_ARG);
  quiet = flags & 1;
  TIMER0[2] = 0xFFFFFFFFu; TIMER0[1] = 0xFFFFFFFFu; TIMER0[0] = 1;
  uint32_t t0 = TIMER0[1];

  gcz_core *d = 0;
  int rc = gcz_core_open(arena, sizeof arena, card_read_at, 0, card_len, &d);
  if (rc) fail("open", d, rc);
  int use_getc = (flags & 4) != 0;
  switch (mode) {
  case 0: break;
  case 1: rc = gcz_core_seek_layer(d, arg); break;
  case 3: rc = gcz_core_seek_offset(d, arg); break;
  case 4: rc = gcz_core_seek_line(d, arg); break;
  case 5: case 6: {
    /* Print ARG lines, "lose power", resume from the saved position. */
    pump(d, use_getc, arg);
    uint64_t offset, line;
    gcz_core_tell(d, &offset, &line);
    gcz_core_close(d);
    rc = gcz_core_open(arena, sizeof arena, card_read_at, 0, card_len, &d);
    if (rc) fail("reopen", d, rc);
    rc = mode == 5 ? gcz_core_seek_offset(d, offset) : gcz_core_seek_line(d, line);
    break;
  }
  default: fail("request", 0, GCZ_CORE_E_ARG);
  }
  if (rc) fail("seek", d, rc);
  pump(d, use_getc, UINT64_MAX);
  flush();
  uint32_t ticks = t0 - TIMER0[1];
  if (flags & 2) {
    uint64_t off, line;
    gcz_core_tell(d, &off, &line);
    eputs("c-decode: decoded="); eput_u64(out_bytes);
    eputs(" lines="); eput_u64(line);
    eputs(" card_reads="); eput_u64(card_reads);
    eputs(" insns="); eput_u64((uint64_t)ticks * 40);
    eputs(" arena_peak="); eput_u64(gcz_core_arena_peak(d));
    eputs(" arena_size="); eput_u64(GCZ_CORE_ARENA_SIZE);
    eputs(" stack_peak="); eput_u64(stack_peak());
    eputs("\n");
  }
  gcz_core_close(d);
  sh_exit(1);
}
