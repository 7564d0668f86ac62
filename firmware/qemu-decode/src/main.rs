//! gcz-core on a Cortex-M4 (QEMU `mps2-an386`): decodes an embedded-profile
//! `.gcz` read through [`gcz_core::ReadAt`] from a memory region that stands
//! for the SD card, line by line into a fixed buffer, and writes the lines to
//! the host's stdout through semihosting. Exit status (semihosting exit): 0
//! after the whole file was decoded and checked, non-zero on any error (the
//! message on stderr), a panic or a fault.
//!
//! The request is in memory, where `scripts/qemu-decode.sh` puts it with
//! QEMU's `-device loader` (so one build serves every file):
//!
//! | address      | word                                                |
//! |--------------|-----------------------------------------------------|
//! | `0x21000000` | magic `GCZQ`                                        |
//! | `0x21000004` | length of the `.gcz` in bytes                       |
//! | `0x21000008` | mode: 0 whole file, 1 from layer, 2 calibrate       |
//! | `0x2100000c` | the layer (mode 1) or loop count (mode 2)           |
//! | `0x21000010` | flags: 1 no output (measure), 2 report on stderr    |
//! | `0x21000100` | the `.gcz` file ("the SD card", at most 15 MiB)     |
//!
//! The report (flag 2) gives the stack's high-water mark (the stack is
//! painted at start), the heap's peak (a counting allocator around
//! `embedded-alloc`), the card reads and the instructions spent decoding
//! (QEMU run with `-icount shift=0`: one instruction per virtual
//! nanosecond, read from the CMSDK timer 0 at 25 MHz, i.e. 40 instructions
//! a tick).

#![no_std]
#![no_main]

extern crate alloc;

use alloc::vec;
use core::alloc::{GlobalAlloc, Layout};
use core::fmt::Write as _;
use core::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio};
use gcz_core::compact::{BlockReader, Model};
use gcz_core::engine::{ReadStop, SeqRead, Sequencer};
use gcz_core::{Error, GczSource, Limits, ReadAt, SEEK_LINE};

// ---------------------------------------------------------------- memory

/// The heap: model 3's tables and one stored block (the documented
/// 32,064 bytes; 32,056 on this 32-bit target), with room for the
/// allocator's rounding (the Z-mode layer probe allocates nothing more).
/// Measured: 32,128 bytes decode whole files and seek.
const HEAP_ARENA: usize = 33 * 1024;

struct Counting {
    heap: embedded_alloc::LlffHeap,
    now: AtomicUsize,
    peak: AtomicUsize,
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { self.heap.alloc(l) };
        if !p.is_null() {
            let now = self.now.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            self.peak.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        self.now.fetch_sub(l.size(), Ordering::Relaxed);
        unsafe { self.heap.dealloc(p, l) }
    }
}

#[global_allocator]
static HEAP: Counting = Counting {
    heap: embedded_alloc::LlffHeap::empty(),
    now: AtomicUsize::new(0),
    peak: AtomicUsize::new(0),
};

const PAINT: u32 = 0x5AC3_A55C;

extern "C" {
    /// cortex-m-rt: the first byte after the static data (the stack's
    /// lowest possible address).
    static mut __sheap: u32;
    /// cortex-m-rt: the initial stack pointer (end of RAM).
    static _stack_start: u32;
}

fn sp() -> usize {
    let sp: usize;
    // SAFETY: reads the stack pointer only.
    unsafe { core::arch::asm!("mov {}, sp", out(reg) sp) };
    sp
}

/// Fills the free stack (below the current frame) with [`PAINT`].
fn paint_stack() {
    let lo = core::ptr::addr_of_mut!(__sheap) as usize;
    let hi = (sp() - 64) & !3;
    let mut p = lo;
    while p < hi {
        // SAFETY: between the static data and this frame: unused stack.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Bytes of stack ever used: from the top down to the lowest word that is
/// not the paint any more.
fn stack_high_water() -> usize {
    let lo = core::ptr::addr_of_mut!(__sheap) as usize;
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = lo;
    // SAFETY: reads RAM between the static data and the stack top.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    top - p
}

fn stack_size() -> usize {
    core::ptr::addr_of!(_stack_start) as usize - core::ptr::addr_of_mut!(__sheap) as usize
}

// ---------------------------------------------------------------- the card

const REQ: usize = 0x2100_0000;
const CARD: usize = 0x2100_0100;
const CARD_MAX: usize = 15 << 20;
const MAGIC: u32 = u32::from_le_bytes(*b"GCZQ");

fn req(word: usize) -> u32 {
    // SAFETY: the PSRAM of mps2-an386, written by QEMU's loader.
    unsafe { core::ptr::read_volatile((REQ + 4 * word) as *const u32) }
}

/// Reads of the card and bytes read (the report).
static READS: AtomicU32 = AtomicU32::new(0);
static READ_BYTES: AtomicU32 = AtomicU32::new(0);

/// The SD card: a region of memory read by copying, as a card driver copies
/// sectors into the caller's buffer.
#[derive(Clone, Copy)]
struct Card {
    data: &'static [u8],
}

impl ReadAt for Card {
    fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> Result<(), ()> {
        let at = usize::try_from(offset).map_err(|_| ())?;
        let end = at.checked_add(buf.len()).ok_or(())?;
        buf.copy_from_slice(self.data.get(at..end).ok_or(())?);
        READS.fetch_add(1, Ordering::Relaxed);
        READ_BYTES.fetch_add(buf.len() as u32, Ordering::Relaxed);
        Ok(())
    }
    fn size(&self) -> u64 {
        self.data.len() as u64
    }
}

/// The card read front to back from `at` (the index and footer checks).
struct CardCursor {
    card: Card,
    at: u64,
}

impl SeqRead for CardCursor {
    fn read_exact(&mut self, buf: &mut [u8]) -> Result<(), ReadStop> {
        self.card
            .read_at(self.at, buf)
            .map_err(|()| ReadStop::End)?;
        self.at += buf.len() as u64;
        Ok(())
    }
    fn read_some(&mut self, buf: &mut [u8]) -> Result<usize, ReadStop> {
        let left = self.card.size().saturating_sub(self.at);
        let n = left.min(buf.len() as u64) as usize;
        self.read_exact(&mut buf[..n])?;
        Ok(n)
    }
}

// ---------------------------------------------------------------- output

/// Lines go to the host in pieces of this buffer (one semihosting call a
/// piece).
struct Out {
    buf: &'static mut [u8; 1024],
    len: usize,
    quiet: bool,
    bytes: u64,
    lines: u64,
}

impl Out {
    fn put(&mut self, s: &[u8]) -> Result<(), Fail> {
        self.bytes += s.len() as u64;
        self.lines += s.iter().filter(|&&b| b == b'\n').count() as u64;
        if self.quiet {
            return Ok(());
        }
        let mut s = s;
        while !s.is_empty() {
            let n = (self.buf.len() - self.len).min(s.len());
            self.buf[self.len..self.len + n].copy_from_slice(&s[..n]);
            self.len += n;
            s = &s[n..];
            if self.len == self.buf.len() {
                self.flush()?;
            }
        }
        Ok(())
    }
    fn flush(&mut self) -> Result<(), Fail> {
        if self.len > 0 {
            let mut o = hio::hstdout().map_err(|()| Fail::Host)?;
            o.write_all(&self.buf[..self.len])
                .map_err(|()| Fail::Host)?;
            self.len = 0;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------- decoding

enum Fail {
    Gcz(Error),
    Request(&'static str),
    #[cfg_attr(not(feature = "seek"), allow(dead_code))]
    NoLayer(u64),
    Host,
}

impl From<Error> for Fail {
    fn from(e: Error) -> Self {
        Fail::Gcz(e)
    }
}

/// Decodes blocks `first..` of `src` line by line into `line`, checking that
/// they follow each other (`seq`), then the index and footer (and, from
/// block 0, the whole-content xxh3).
fn decode_from(
    src: &mut GczSource<Card>,
    card: Card,
    mut seq: Sequencer,
    first: usize,
    bufs: (&mut [u8], &mut Model, &mut [u8]),
    out: &mut Out,
) -> Result<(), Fail> {
    let (input, model, line) = bufs;
    for i in first..src.block_count() {
        let b = src.read_block(i, input)?;
        seq.block(&b.header, b.stored_size)?;
        let mut r = BlockReader::open(model, &b.header, b.payload, b.place)?;
        loop {
            let (n, _ends_line) = r.read_line(line)?;
            if n == 0 {
                break;
            }
            seq.content(&line[..n]);
            out.put(&line[..n])?;
        }
    }
    let mut rest = CardCursor {
        card,
        at: src.footer.index_offset + 4,
    };
    seq.finish(&mut rest)?;
    Ok(())
}

fn run(
    card: Card,
    (mode, arg): (u32, u32),
    line: &mut [u8; SEEK_LINE],
    out: &mut Out,
) -> Result<(), Fail> {
    let limits = Limits::EMBEDDED;
    let mut src = GczSource::open(card, limits)?;
    let mut input = vec![0u8; limits.max_block_stored as usize];
    let mut model = Model::new();
    let count = src.block_count();
    if mode == 0 {
        let mut seq = Sequencer::new(&src.header);
        seq.expect_index(src.footer.index_offset, count as u64);
        let bufs = (&mut input[..], &mut model, &mut line[..]);
        return decode_from(&mut src, card, seq, 0, bufs, out);
    }
    seek_and_decode(&mut src, card, u64::from(arg), (input, model, line), out)
}

#[cfg(not(feature = "seek"))]
fn seek_and_decode(
    _: &mut GczSource<Card>,
    _: Card,
    _: u64,
    _: (alloc::vec::Vec<u8>, Model, &mut [u8; SEEK_LINE]),
    _: &mut Out,
) -> Result<(), Fail> {
    Err(Fail::Request("built without the layer seek (feature seek)"))
}

/// From the first line of `layer` to the end of the file.
#[cfg(feature = "seek")]
fn seek_and_decode(
    src: &mut GczSource<Card>,
    card: Card,
    layer: u64,
    (mut input, mut model, line): (alloc::vec::Vec<u8>, Model, &mut [u8; SEEK_LINE]),
    out: &mut Out,
) -> Result<(), Fail> {
    let count = src.block_count();
    let Some(mut s) = src.seek_layer(layer, &mut input, &mut model, line)? else {
        return Err(Fail::NoLayer(layer));
    };
    let mut piece = [0u8; 256];
    loop {
        let n = s.read(&mut piece)?;
        if n == 0 {
            break;
        }
        out.put(&piece[..n])?;
    }
    let next = s.block + 1;
    let model = s.into_model();
    if next >= count {
        // The seek's block was the last (it ends at the index by its size).
        return Ok(());
    }
    let e = src.entry(next)?;
    let mut seq = Sequencer::resume(&src.header, next as u64, &e);
    seq.expect_index(src.footer.index_offset, count as u64);
    decode_from(
        src,
        card,
        seq,
        next,
        (&mut input[..], model, &mut line[..]),
        out,
    )
}

// ---------------------------------------------------------------- timing

/// CMSDK APB timer 0 of the mps2 boards (25 MHz, counts down).
const TIMER0: usize = 0x4000_0000;

fn timer_start() {
    // SAFETY: the timer's registers (CTRL, VALUE, RELOAD).
    unsafe {
        core::ptr::write_volatile((TIMER0 + 8) as *mut u32, u32::MAX);
        core::ptr::write_volatile((TIMER0 + 4) as *mut u32, u32::MAX);
        core::ptr::write_volatile(TIMER0 as *mut u32, 1);
    }
}

fn timer_ticks() -> u32 {
    // SAFETY: reads the timer's VALUE.
    u32::MAX - unsafe { core::ptr::read_volatile((TIMER0 + 4) as *const u32) }
}

/// Under `-icount shift=0`, instructions = ticks x 40 (1 ns a instruction,
/// 40 ns a tick at 25 MHz).
const INSNS_PER_TICK: u64 = 40;

/// `n` turns of a two-instruction loop: checks the timing method.
fn calibrate(n: u32) {
    if n == 0 {
        return;
    }
    // SAFETY: a counted loop on a scratch register.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {0}, {0}, #1",
            "bne 2b",
            inout(reg) n => _,
            options(nomem, nostack),
        );
    }
}

// ---------------------------------------------------------------- main

fn eprint(args: core::fmt::Arguments) {
    if let Ok(mut e) = hio::hstderr() {
        let _ = e.write_fmt(args);
    }
}

#[entry]
fn main() -> ! {
    paint_stack();
    // SAFETY: the arena is handed to the allocator once, before any use.
    unsafe {
        static mut ARENA: [u8; HEAP_ARENA] = [0; HEAP_ARENA];
        HEAP.heap
            .init(core::ptr::addr_of_mut!(ARENA) as usize, HEAP_ARENA);
    }
    let (mode, arg, flags) = (req(2), req(3), req(4));
    // The firmware's buffers are static (not on the stack): the output
    // piece and the line buffer (SEEK_LINE bytes, the layer seek's).
    let (Some(obuf), Some(line)) = (
        cortex_m::singleton!(: [u8; 1024] = [0; 1024]),
        cortex_m::singleton!(: [u8; SEEK_LINE] = [0; SEEK_LINE]),
    ) else {
        panic!("buffers taken twice");
    };
    let mut out = Out {
        buf: obuf,
        len: 0,
        quiet: flags & 1 != 0,
        bytes: 0,
        lines: 0,
    };
    let len = req(1) as usize;
    let result = if req(0) != MAGIC {
        Err(Fail::Request("no request at 0x21000000 (see main.rs)"))
    } else if len > CARD_MAX {
        Err(Fail::Request("the file is larger than the card region"))
    } else {
        // SAFETY: the loader put `len` bytes at CARD (PSRAM, 16 MiB).
        let data = unsafe { core::slice::from_raw_parts(CARD as *const u8, len) };
        let card = Card { data };
        timer_start();
        let t0 = timer_ticks();
        let r = if mode == 2 {
            calibrate(arg);
            Ok(())
        } else if mode <= 1 {
            run(card, (mode, arg), line, &mut out).and_then(|()| out.flush())
        } else {
            Err(Fail::Request("unknown mode"))
        };
        let ticks = timer_ticks().wrapping_sub(t0);
        if flags & 2 != 0 {
            let insns = u64::from(ticks) * INSNS_PER_TICK;
            eprint(format_args!(
                "qemu-decode: decoded={} lines={} card_reads={} card_bytes={} \
                 insns={} heap_peak={} heap_arena={} stack_peak={} stack_size={} model_heap={}\n",
                out.bytes,
                out.lines,
                READS.load(Ordering::Relaxed),
                READ_BYTES.load(Ordering::Relaxed),
                insns,
                HEAP.peak.load(Ordering::Relaxed),
                HEAP_ARENA,
                stack_high_water(),
                stack_size(),
                Model::HEAP_BYTES,
            ));
        }
        r
    };
    match result {
        Ok(()) => debug::exit(debug::EXIT_SUCCESS),
        Err(f) => {
            let _ = out.flush();
            match f {
                Fail::Gcz(e) => eprint(format_args!("qemu-decode: error: {e}\n")),
                Fail::Request(m) => eprint(format_args!("qemu-decode: error: {m}\n")),
                Fail::NoLayer(n) => eprint(format_args!(
                    "qemu-decode: error: the file has no layer {n}\n"
                )),
                Fail::Host => eprint(format_args!(
                    "qemu-decode: error: semihosting write failed\n"
                )),
            }
            debug::exit(debug::EXIT_FAILURE)
        }
    }
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    eprint(format_args!("qemu-decode: panic: {info}\n"));
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    eprint(format_args!(
        "qemu-decode: hard fault at pc {:#010x}\n",
        ef.pc()
    ));
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}
