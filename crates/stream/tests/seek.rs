//! Seeking and streaming against an independent reading of FORMAT.md
//! section 6 on the original bytes.
//!
//! The layer rule as written there: the first 2 MiB (the probe) decide the
//! mode. With a marker comment in it (`;LAYER_CHANGE`, `;LAYER:n`,
//! `;LAYER_START`, `; CHANGE_LAYER`, `; layer n`), exactly the marker lines
//! start layers (one per run of markers separated only by comment or blank
//! lines). Without, layer 1 starts at the last G0/G1 line with a Z
//! word before the first extruding XY move (E rises while X or Y changes),
//! or at that move if no Z line precedes it (no extruding move in the
//! probe: layer 0 only); later, a G0/G1 Z above every Z since layer 1
//! starts a layer. Lines over 4096 bytes are ignored.
//! `expected_layer_starts` implements that reading here, independently of
//! `gcz_gcode::layers` (its own E tracking included).

use std::io::{Cursor, Read};
use std::path::PathBuf;

use gcz_codec::{encode, EncodeOptions, ModelChoice};
use gcz_stream::{Decoder, Error, Position};
use proptest::prelude::*;

mod common;
use common::{move_z, trim};

const PROBE: usize = 2 << 20;
const MAX_LINE: usize = 4096;

fn is_marker(line: &[u8]) -> bool {
    let t = trim(line);
    let Some(r) = t.strip_prefix(b";") else {
        return false;
    };
    let r = trim(r);
    r.starts_with(b"LAYER_CHANGE")
        || r.starts_with(b"LAYER:")
        || r.starts_with(b"LAYER_START")
        || r.starts_with(b"CHANGE_LAYER")
        || (r.len() > 6 && r[..6].eq_ignore_ascii_case(b"layer ") && r[6].is_ascii_digit())
}

/// A small E/XY tracker (Marlin 2 modes: G90/G91 set E too, M82/M83 set E
/// alone; G92 sets the named axes): does the line extrude while moving in XY?
#[derive(Default)]
struct Extrusion {
    rel: bool,
    rel_e: bool,
    x: f64,
    y: f64,
    e: f64,
}

impl Extrusion {
    fn feed(&mut self, line: &[u8]) -> bool {
        let s = String::from_utf8_lossy(line);
        let code = s
            .split([';', '('])
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_uppercase();
        let mut words = code.split_whitespace().filter(|w| !w.starts_with('N'));
        let Some(cmd) = words.next() else {
            return false;
        };
        let val = |w: &str| {
            let mut c = w.chars();
            c.next();
            c.as_str().parse::<f64>().ok()
        };
        let args: Vec<(char, f64)> = words
            .filter_map(|w| Some((w.chars().next()?, val(w)?)))
            .collect();
        let get = |c: char| args.iter().find(|a| a.0 == c).map(|a| a.1);
        match cmd {
            "G90" => (self.rel, self.rel_e) = (false, false),
            "G91" => (self.rel, self.rel_e) = (true, true),
            "M82" => self.rel_e = false,
            "M83" => self.rel_e = true,
            "G92" => {
                if args.is_empty() {
                    (self.x, self.y, self.e) = (0.0, 0.0, 0.0);
                }
                self.x = get('X').unwrap_or(self.x);
                self.y = get('Y').unwrap_or(self.y);
                self.e = get('E').unwrap_or(self.e);
            }
            "G28" => (self.x, self.y) = (0.0, 0.0),
            "G0" | "G1" | "G00" | "G01" => {
                let step = |old: f64, v: Option<f64>, rel: bool| match v {
                    Some(v) if rel => old + v,
                    Some(v) => v,
                    None => old,
                };
                let x = step(self.x, get('X'), self.rel);
                let y = step(self.y, get('Y'), self.rel);
                let e = step(self.e, get('E'), self.rel_e);
                let ext = e > self.e && (x != self.x || y != self.y);
                (self.x, self.y, self.e) = (x, y, e);
                return ext;
            }
            _ => {}
        }
        false
    }
}

/// Byte offsets where layers 1, 2, ... start.
fn expected_layer_starts(orig: &[u8]) -> Vec<usize> {
    let mut lines = Vec::new();
    let mut pos = 0;
    while pos < orig.len() {
        let end = orig[pos..]
            .iter()
            .position(|c| *c == b'\n')
            .map_or(orig.len(), |i| pos + i + 1);
        if end - pos <= MAX_LINE {
            lines.push((pos, &orig[pos..end]));
        }
        pos = end;
    }
    let probe = |p: usize, l: &[u8]| p + l.len() <= PROBE;
    if lines.iter().any(|&(p, l)| probe(p, l) && is_marker(l)) {
        // A marker after a marker and only comment/blank lines is the same
        // layer change.
        let mut starts = Vec::new();
        let mut run = false;
        for &(p, l) in &lines {
            if is_marker(l) {
                if !run {
                    starts.push(p);
                }
                run = true;
            } else if !matches!(trim(l).first(), None | Some(b';' | b'\r' | b'\n')) {
                run = false;
            }
        }
        return starts;
    }
    let mut ex = Extrusion::default();
    let mut last_z = None;
    let mut layer1 = None;
    for &(p, l) in lines.iter().take_while(|&&(p, l)| probe(p, l)) {
        if move_z(l).is_some() {
            last_z = Some(p);
        }
        if ex.feed(l) {
            layer1 = Some(last_z.unwrap_or(p));
            break;
        }
    }
    // No extruding move in the probe: layer 0 only.
    let Some(l1) = layer1 else {
        return Vec::new();
    };
    let mut starts = vec![l1];
    let mut max_z = lines
        .iter()
        .find(|x| x.0 == l1)
        .and_then(|x| move_z(x.1))
        .unwrap_or(f64::NEG_INFINITY);
    for &(p, l) in lines.iter().filter(|x| x.0 > l1) {
        if let Some(z) = move_z(l) {
            if z.is_finite() && z > max_z + 1e-9 {
                starts.push(p);
                max_z = z;
            }
        }
    }
    starts
}

fn line_starts(orig: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        orig.iter()
            .enumerate()
            .filter(|(_, c)| **c == b'\n')
            .map(|(i, _)| i + 1),
    );
    v
}

fn gcz_of(orig: &[u8], block_size: usize, model: ModelChoice) -> Vec<u8> {
    encode(
        orig,
        &EncodeOptions {
            block_size,
            zstd_level: 3,
            model,
            level: Default::default(),
        },
    )
    .unwrap()
}

fn tail_from(d: &mut Decoder<Cursor<&Vec<u8>>>, limit: Option<usize>) -> Vec<u8> {
    let mut v = Vec::new();
    match limit {
        None => {
            d.read_to_end(&mut v).unwrap();
        }
        Some(n) => {
            d.take(n as u64).read_to_end(&mut v).unwrap();
        }
    }
    v
}

// `is_multiple_of` needs Rust 1.87; the workspace's rust-version is 1.80.
#[allow(clippy::manual_is_multiple_of)]
/// Every check on one file. `full_tails`: compare the whole tail after every
/// seek (else the first 4 KiB, and the whole tail for a few targets).
fn check(orig: &[u8], block_size: usize, model: ModelChoice, full_tails: bool) {
    let gcz = gcz_of(orig, block_size, model);
    let ctx = format!("block size {block_size}, {} bytes", orig.len());

    // Sequential: lines and bytes.
    let mut d = Decoder::open(&gcz[..]).unwrap();
    let mut joined = Vec::with_capacity(orig.len());
    let mut count = 0usize;
    while let Some(l) = d.next_line().unwrap() {
        assert!(!l.is_empty());
        assert!(l.ends_with(b"\n") || joined.len() + l.len() == orig.len());
        joined.extend_from_slice(l);
        count += 1;
    }
    assert_eq!(joined, orig, "{ctx}");
    assert_eq!(
        count,
        line_starts(orig).len() - usize::from(orig.ends_with(b"\n") || orig.is_empty())
    );
    let mut bytes = Vec::new();
    Decoder::open(&gcz[..])
        .unwrap()
        .read_to_end(&mut bytes)
        .unwrap();
    assert_eq!(bytes, orig, "{ctx}");

    let starts = expected_layer_starts(orig);
    let lines = line_starts(orig);
    let cur = Cursor::new(&gcz);
    let mut d = Decoder::open_seekable(cur).unwrap();
    assert_eq!(d.layer_count().unwrap(), starts.len() as u64 + 1, "{ctx}");

    // Every layer.
    let few = [1usize, starts.len() / 2, starts.len()];
    for l in 0..=starts.len() {
        let want = if l == 0 { 0 } else { starts[l - 1] };
        d.seek_to_layer(l as u64)
            .unwrap_or_else(|e| panic!("{ctx}: layer {l}: {e}"));
        let p = d.position().unwrap();
        assert_eq!(p.offset, want as u64, "{ctx}: layer {l} starts at");
        // Layer 0 is empty when the file starts with a layer start.
        let want_layer = starts.partition_point(|&s| s <= want) as u64;
        assert_eq!(
            p.layer, want_layer,
            "{ctx}: position layer after seeking layer {l}"
        );
        assert!(want_layer == l as u64 || (l == 0 && want_layer == 1));
        let full = full_tails || few.contains(&l);
        let tail = tail_from(&mut d, if full { None } else { Some(4096) });
        let end = if full {
            orig.len()
        } else {
            (want + 4096).min(orig.len())
        };
        assert!(tail == orig[want..end], "{ctx}: tail from layer {l}");
    }
    assert!(matches!(
        d.seek_to_layer(starts.len() as u64 + 1),
        Err(Error::OutOfRange { .. })
    ));

    // Lines: all for small files, a sample otherwise.
    let step = (lines.len() / 300).max(1);
    for (n, &at) in lines.iter().enumerate().step_by(step) {
        d.seek_to_line(n as u64)
            .unwrap_or_else(|e| panic!("{ctx}: line {n}: {e}"));
        let p = d.position().unwrap();
        assert_eq!((p.offset, p.line), (at as u64, n as u64), "{ctx}: line {n}");
        let got = d.next_line().unwrap().map(|l| l.to_vec());
        let end = lines.get(n + 1).copied().unwrap_or(orig.len());
        if at < orig.len() {
            assert_eq!(got.as_deref(), Some(&orig[at..end]), "{ctx}: line {n}");
        } else {
            assert_eq!(got, None);
        }
    }
    let nl = lines.len() as u64 - 1;
    assert!(matches!(
        d.seek_to_line(nl + 1),
        Err(Error::OutOfRange { .. })
    ));

    // Offsets, and saved positions resumed in a fresh decoder.
    let step = (orig.len() / 200).max(1);
    let mut saved: Vec<(Position, usize)> = Vec::new();
    for off in (0..=orig.len()).step_by(step).chain([orig.len()]) {
        d.seek_to_offset(off as u64).unwrap();
        let p = d.position().unwrap();
        assert_eq!(p.offset, off as u64);
        assert_eq!(p.line, lines.partition_point(|&s| s <= off) as u64 - 1);
        let want_layer = starts.partition_point(|&s| s <= off) as u64;
        // Lines that start a layer: the byte is on the new layer's line.
        assert_eq!(p.layer, want_layer, "{ctx}: layer at byte {off}");
        let tail = tail_from(&mut d, Some(512));
        assert_eq!(tail, orig[off..(off + 512).min(orig.len())]);
        saved.push((p, off));
    }
    assert!(matches!(
        d.seek_to_offset(orig.len() as u64 + 1),
        Err(Error::OutOfRange { .. })
    ));
    let mut d2 = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
    for (p, off) in saved.iter().rev().step_by(7) {
        d2.seek_to_position(p).unwrap();
        let mut rest = Vec::new();
        d2.read_to_end(&mut rest).unwrap();
        assert!(rest == orig[*off..], "{ctx}: resume at {p:?}");
    }
    if let Some((p, _)) = saved.iter().find(|(p, _)| p.offset_in_block > 0) {
        let mut bad = *p;
        bad.line += 1;
        assert!(matches!(
            d2.seek_to_position(&bad),
            Err(Error::BadPosition(_))
        ));
        bad = *p;
        bad.offset += 1;
        assert!(matches!(
            d2.seek_to_position(&bad),
            Err(Error::BadPosition(_))
        ));
    }

    // Position while streaming, seekable (index-checked) and sequential.
    for seekable in [true, false] {
        let mut d: Decoder<Cursor<&Vec<u8>>> = if seekable {
            Decoder::open_seekable(Cursor::new(&gcz)).unwrap()
        } else {
            Decoder::open(Cursor::new(&gcz)).unwrap()
        };
        let step = (lines.len() / 2000).max(1);
        let mut n = 0usize;
        loop {
            if n % step == 0 {
                let p = d.position().unwrap();
                // After n lines: the start of line n, or the end of the file.
                let at = lines.get(n).copied().unwrap_or(orig.len()).min(orig.len());
                assert_eq!(p.offset, at as u64);
                assert_eq!(p.line, lines.partition_point(|&s| s <= at) as u64 - 1);
                if at < orig.len() {
                    let want = starts.partition_point(|&s| s <= at) as u64;
                    assert_eq!(
                        p.layer, want,
                        "{ctx}: seekable {seekable}: layer of line {n}"
                    );
                }
            }
            if d.next_line().unwrap().is_none() {
                break;
            }
            n += 1;
        }
    }
}

fn testdata() -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "gcode"))
        .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
        .collect();
    v.sort();
    assert!(v.len() >= 5);
    v
}

#[test]
fn testdata_every_layer_line_and_offset() {
    for (name, orig) in testdata() {
        eprintln!("{name}");
        for bs in [2 << 20, 16 << 10, 1024] {
            check(&orig, bs, ModelChoice::Auto, true);
        }
        check(&orig, 300, ModelChoice::Verbatim, false);
    }
}

#[test]
fn corpus_every_layer() {
    for f in [
        "generated/prusaslicer/benchy_0.2_rectilinear.gcode",
        "generated/curaengine/benchy_0.3_cubic20_relE.gcode",
        "generated/slic3r/calibration_cube25_0.2_rectilinear.gcode",
        "public/demestav__3D-Printing/freecad_motor_mount_kisslicer.gcode",
    ] {
        let Some(p) = gcz_testkit::corpus_file("corpus_every_layer", f) else {
            continue;
        };
        let orig = std::fs::read(&p).unwrap();
        eprintln!("{f}");
        check(&orig, 64 << 10, ModelChoice::Verbatim, false);
    }
}

#[test]
fn start_gcode_is_layer_0() {
    // A PrusaSlicer-style start: Z moves, then markers: the markers alone
    // start layers (bytes 20 and 48, counted by hand: "G1 Z5 F3000\n" 12 +
    // "G1 Z0.2\n" 8; + 14 + 8 + 6).
    let g = b"G1 Z5 F3000\nG1 Z0.2\n;LAYER_CHANGE\nG1 Z0.2\nG1 X1\n;LAYER_CHANGE\nG1 Z0.4\n";
    assert_eq!(expected_layer_starts(g), vec![20, 48]);
    let gcz = gcz_of(g, 1 << 20, ModelChoice::Verbatim);
    let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
    assert_eq!(d.layer_count().unwrap(), 3);
    d.seek_to_layer(1).unwrap();
    assert_eq!(d.position().unwrap().offset, 20);
    // Without markers: the Z move before the first extrusion is layer 1
    // (byte 12, after "G1 Z5 F3000\n"), the lift to Z5 is not a layer; the
    // hop to 0.6 above the layer is (byte 32 = 12 + 8 + "G1 X1 Y1 E1\n" 12),
    // 0.4 below it is not.
    let g = b"G1 Z5 F3000\nG1 Z0.2\nG1 X1 Y1 E1\nG1 Z0.6\nG1 Z0.4\nG1 X2 E2\n";
    assert_eq!(expected_layer_starts(g), vec![12, 32]);
    for bs in [1 << 20, 8] {
        let gcz = gcz_of(g, bs, ModelChoice::Verbatim);
        let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
        assert_eq!(d.layer_count().unwrap(), 3);
        d.seek_to_layer(1).unwrap();
        assert_eq!(d.position().unwrap().offset, 12);
    }
}

#[test]
fn empty_and_tiny_files() {
    for orig in [&b""[..], b"\n", b"G1 X1", b";LAYER_CHANGE", b"G1 Z1\nG1 Z2"] {
        check(orig, 1 << 20, ModelChoice::Auto, true);
        check(orig, 1, ModelChoice::Verbatim, true);
    }
}

#[test]
fn long_lines_cross_blocks() {
    let mut orig = b";LAYER_CHANGE\nG1 Z0.2\n; ".to_vec();
    orig.extend(std::iter::repeat_n(b'x', 5000));
    orig.extend_from_slice(b"\n;LAYER_CHANGE\nG1 Z0.4\nG1 X1\n");
    check(&orig, 1000, ModelChoice::Verbatim, true);
    // next_line joins the pieces; the line limit stops a longer one.
    let gcz = gcz_of(&orig, 1000, ModelChoice::Verbatim);
    let mut d = Decoder::open(&gcz[..]).unwrap();
    d.set_max_line(4000);
    d.next_line().unwrap();
    d.next_line().unwrap();
    let e = d.next_line().unwrap_err();
    assert!(
        matches!(
            e,
            Error::LineTooLong {
                line: 2,
                offset: 22,
                ..
            }
        ),
        "{e}"
    );
}

fn gcode_line() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(b";LAYER_CHANGE".to_vec()),
        (0u32..40).prop_map(|n| format!(";LAYER:{n}").into_bytes()),
        (0u32..40).prop_map(|n| format!("; layer {n}, z = x").into_bytes()),
        (0u32..60).prop_map(|z| format!("G1 Z{}.{} F300", z / 10, z % 10).into_bytes()),
        (0u32..60).prop_map(|z| format!("G0 X1 Z{} ; travel", z as f64 / 7.0).into_bytes()),
        (0u32..999, 0u32..999).prop_map(|(x, y)| format!("G1 X{x}.5 Y{y} E0.1").into_bytes()),
        Just(b"".to_vec()),
        Just(b"M104 S200\r".to_vec()),
        prop::collection::vec(
            any::<u8>().prop_map(|c| if c == b'\n' { b' ' } else { c }),
            0..300
        ),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_gcode_seeks(lines in prop::collection::vec(gcode_line(), 0..120),
                          newline_at_end in any::<bool>(),
                          bs in 1usize..700,
                          targets in prop::collection::vec(any::<u64>(), 8)) {
        let mut orig = lines.join(&b"\n"[..]);
        if newline_at_end && !orig.is_empty() {
            orig.push(b'\n');
        }
        check(&orig, bs, ModelChoice::Verbatim, true);
        // Random targets, in range or not: never a panic, in-range ones exact.
        let gcz = gcz_of(&orig, bs, ModelChoice::Auto);
        let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
        for t in targets {
            let off = t % (orig.len() as u64 + 3);
            match d.seek_to_offset(off) {
                Ok(()) => {
                    let mut rest = Vec::new();
                    d.read_to_end(&mut rest).unwrap();
                    prop_assert_eq!(&rest[..], &orig[off as usize..]);
                }
                Err(Error::OutOfRange { .. }) => prop_assert!(off > orig.len() as u64),
                Err(e) => panic!("{e}"),
            }
            let _ = d.seek_to_layer(t % 50);
            let _ = d.seek_to_line(t % 200);
        }
    }

    #[test]
    fn damaged_files_error_never_panic(seed in prop::collection::vec(gcode_line(), 1..60),
                                       at in any::<usize>(), bit in 0u8..8, cut in any::<bool>(),
                                       t in any::<u64>()) {
        let orig = seed.join(&b"\n"[..]);
        let mut gcz = gcz_of(&orig, 200, ModelChoice::Auto);
        let i = at % gcz.len();
        if cut {
            gcz.truncate(i);
        } else {
            gcz[i] ^= 1 << bit;
        }
        // Every byte is covered by a checksum or a magic: a full read fails.
        let mut out = Vec::new();
        let r = Decoder::open(&gcz[..]).and_then(|mut d| {
            std::io::copy(&mut d, &mut out).map_err(Error::from)
        });
        prop_assert!(r.is_err(), "damage at {} not detected", i);
        if let Ok(mut d) = Decoder::open_seekable(Cursor::new(&gcz)) {
            let _ = d.seek_to_layer(t % 20);
            let _ = d.position();
            let _ = d.read_to_end(&mut out);
            let _ = d.seek_to_line(t % 100);
            while let Ok(Some(_)) = d.next_line() {}
        }
    }
}

#[test]
fn errors_name_the_block() {
    let orig: Vec<u8> = (0..400)
        .flat_map(|i| {
            format!(";LAYER_CHANGE\nG1 Z{}\nG1 X{i} Y2 E3\n", i as f64 * 0.2).into_bytes()
        })
        .collect();
    let mut gcz = gcz_of(&orig, 1000, ModelChoice::Verbatim);
    let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
    d.seek_to_layer(200).unwrap();
    let p = d.position().unwrap();
    // Damage the payload of that block.
    let ix = gcz_codec::read_index(&gcz, &Default::default()).unwrap();
    let off = ix.blocks[p.block as usize].block_offset as usize;
    gcz[off + 40] ^= 0x55;
    let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
    let e = d.seek_to_layer(200).unwrap_err();
    assert_eq!(e.block(), Some(p.block));
    assert!(
        e.to_string()
            .contains(&format!("block {} (at byte {off})", p.block)),
        "{e}"
    );
    // Sequential reading hands out every byte before the damaged block, then stops.
    let mut d = Decoder::open(&gcz[..]).unwrap();
    let mut out = Vec::new();
    let e = loop {
        match d.next_line() {
            Ok(Some(l)) => out.extend_from_slice(l),
            Ok(None) => panic!("damage not found"),
            Err(e) => break e,
        }
    };
    assert_eq!(e.block(), Some(p.block));
    assert_eq!(
        out,
        orig[..ix.blocks[p.block as usize].decoded_offset as usize]
    );
    assert!(matches!(d.next_line(), Err(Error::Stopped { .. })));
    // A seek past the damage resumes.
    let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
    d.seek_to_layer(300).unwrap();
    let mut rest = Vec::new();
    d.read_to_end(&mut rest).unwrap();
    assert!(rest.len() < orig.len() && orig.ends_with(&rest));
}

#[test]
fn regression_markers_and_z_moves_at_small_blocks() {
    let lines = [
        "; layer 0, z = x",
        "M104 S200\r",
        "; layer 0, z = x",
        "G0 X1 Z0 ; travel",
        "M104 S200\r",
        "G0 X1 Z0 ; travel",
        "; layer 0, z = x",
        "M104 S200\r",
        "G0 X1 Z0 ; travel",
        "G0 X1 Z2 ; travel",
        "; layer 14, z = x",
        "; layer 20, z = x",
        "G0 X1 Z2.2857142857142856 ; travel",
        "G0 X1 Z6.857142857142857 ; travel",
    ];
    let orig = lines.join("\n").into_bytes();
    check(&orig, 35, ModelChoice::Verbatim, true);
}

#[test]
fn sequential_z_mode_layer_1_across_blocks() {
    // Z mode; layer 1 ("G1 Z0.2" at byte 6) is in block 0 (8-byte blocks),
    // the first extrusion that places it only in a later block.
    let g = b"G1 Z5\nG1 Z0.2\nG1 X1 Y1\nG1 X2 Y2\nG1 X1 Y1 E1\n";
    assert_eq!(expected_layer_starts(g), vec![6]);
    let gcz = gcz_of(g, 8, ModelChoice::Verbatim);
    for seekable in [true, false] {
        let mut d: Decoder<Cursor<&Vec<u8>>> = if seekable {
            Decoder::open_seekable(Cursor::new(&gcz)).unwrap()
        } else {
            Decoder::open(Cursor::new(&gcz)).unwrap()
        };
        let mut layers = Vec::new();
        loop {
            let p = d.position().unwrap();
            layers.push(p.layer);
            if d.next_line().unwrap().is_none() {
                break;
            }
        }
        assert_eq!(layers, vec![0, 1, 1, 1, 1, 1], "seekable {seekable}");
    }
}
