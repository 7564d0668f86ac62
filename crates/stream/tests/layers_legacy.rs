//! Files written before the header named the layer rule (header flags 0)
//! still seek as they did. The fixtures in `layers_data/` were written by
//! gcz at commit ae6da4c (before the rule changed): `gcz encode --block-size
//! 4K testdata/{prusa_box10_grid,slic3r_pyramid}.gcode`. Their layers follow
//! the old rule, re-implemented here independently as the old tests had it:
//! a layer starts at a marker comment, and, until the first marker, at a
//! G0/G1 move to a Z above every Z so far; lines longer than twice the block
//! size never start one.

use std::io::{Cursor, Read};
use std::path::PathBuf;

use gcz_stream::Decoder;

mod common;
use common::{move_z, trim};

fn is_marker(line: &[u8]) -> bool {
    let t = trim(line);
    let Some(r) = t.strip_prefix(b";") else {
        return false;
    };
    let r = trim(r);
    r.starts_with(b"LAYER_CHANGE")
        || r.starts_with(b"LAYER:")
        || r.starts_with(b"LAYER_START")
        || (r.len() > 6 && r[..6].eq_ignore_ascii_case(b"layer ") && r[6].is_ascii_digit())
}

fn legacy_starts(orig: &[u8], block_size: usize) -> Vec<usize> {
    let mut starts = Vec::new();
    let mut seen_marker = false;
    let mut max_z = f64::NEG_INFINITY;
    let mut pos = 0;
    while pos < orig.len() {
        let end = orig[pos..]
            .iter()
            .position(|c| *c == b'\n')
            .map_or(orig.len(), |i| pos + i + 1);
        let line = &orig[pos..end];
        if line.len() <= 2 * block_size {
            if is_marker(line) {
                seen_marker = true;
                starts.push(pos);
            } else if let Some(z) = move_z(line) {
                if !seen_marker && z.is_finite() && z > max_z + 1e-9 {
                    starts.push(pos);
                }
                if z > max_z {
                    max_z = z;
                }
            }
        }
        pos = end;
    }
    starts
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn legacy_files_seek_as_before() {
    for (name, layers) in [("prusa_box10_grid", 50u64), ("slic3r_pyramid", 18)] {
        let orig = std::fs::read(root().join(format!("../../testdata/{name}.gcode"))).unwrap();
        let gcz =
            std::fs::read(root().join(format!("tests/layers_data/{name}.legacy4k.gcz"))).unwrap();
        // Header flags 0: the legacy rule.
        assert_eq!(u16::from_le_bytes([gcz[10], gcz[11]]), 0);
        let starts = legacy_starts(&orig, 4096);
        // The counts the old `gcz info` printed for these files.
        assert_eq!(starts.len() as u64, layers, "{name}");
        let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
        assert_eq!(d.layer_count().unwrap(), layers + 1, "{name}");
        for (k, &at) in starts.iter().enumerate() {
            d.seek_to_layer(k as u64 + 1).unwrap();
            let p = d.position().unwrap();
            assert_eq!(p.offset, at as u64, "{name}: layer {}", k + 1);
            assert_eq!(p.layer, k as u64 + 1);
            let mut tail = Vec::new();
            d.read_to_end(&mut tail).unwrap();
            assert!(tail == orig[at..], "{name}: tail of layer {}", k + 1);
        }
        // The layer of every line, read from the start.
        for seekable in [false, true] {
            let mut d = if seekable {
                Decoder::open_seekable(Cursor::new(&gcz)).unwrap()
            } else {
                Decoder::open(Cursor::new(&gcz)).unwrap()
            };
            let mut at = 0usize;
            loop {
                let p = d.position().unwrap();
                if at < orig.len() {
                    let want = starts.partition_point(|&s| s <= at) as u64;
                    assert_eq!(p.layer, want, "{name}: byte {at} (seekable {seekable})");
                }
                match d.next_line().unwrap() {
                    Some(l) => at += l.len(),
                    None => break,
                }
            }
        }
    }
}
