//! The block index's layers (FORMAT.md section 6) agree with the layer rule
//! run over the whole original, at any block size, and the streaming
//! encoder (any read sizes) writes the same file as the whole-buffer one.

use gcz_codec::container::{
    FileHeader, BLOCK_LAYER1, BLOCK_LAYER_START, BLOCK_MARKER_RUN, BLOCK_MID_LINE,
};
use gcz_codec::layers::{mode_from_header_flags, LayerMode, LayerRule, LayerTracker};
use gcz_codec::{encode, encode_reader, read_index, EncodeOptions, Limits, ModelChoice};
use proptest::prelude::*;
use std::io::Read;
use std::path::PathBuf;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// For every line of `data`: (start offset, layer of the line, started a
/// layer, in a marker run after it).
fn line_layers(data: &[u8]) -> (LayerRule, Vec<(u64, u64, bool, bool)>) {
    let rule = LayerRule::detect(data, true);
    let mut t = LayerTracker::new(rule);
    let mut off = 0u64;
    let mut v = Vec::new();
    for l in data.split_inclusive(|&c| c == b'\n') {
        let s = t.feed(off, l);
        v.push((off, t.layer(), s, t.in_marker_run()));
        off += l.len() as u64;
    }
    (rule, v)
}

fn check_index(data: &[u8], block_size: usize) {
    check_index_with(data, block_size, ModelChoice::Auto)
}

/// The index depends on the cut, not on the model: `Verbatim` is faster.
fn check_index_with(data: &[u8], block_size: usize, model: ModelChoice) {
    let opts = EncodeOptions {
        block_size,
        model,
        ..EncodeOptions::default()
    };
    let gcz = encode(data, &opts).unwrap();
    let (rule, lines) = line_layers(data);
    let h = FileHeader::parse(&gcz).unwrap();
    assert_eq!(mode_from_header_flags(h.flags), rule.mode);
    let ix = read_index(&gcz, &Limits::DEFAULT).unwrap();
    // Where layer 1 starts, if it does.
    let l1 = lines.iter().find(|l| l.2 && l.1 == 1).map(|l| l.0);
    for (n, e) in ix.blocks.iter().enumerate() {
        let end = ix
            .blocks
            .get(n + 1)
            .map_or(data.len() as u64, |b| b.decoded_offset);
        let l1_inside = l1.is_some_and(|p| p > e.decoded_offset && p < end);
        assert_eq!(
            e.flags & BLOCK_LAYER1 != 0,
            l1_inside && rule.mode == LayerMode::ZMoves,
            "block {n} (block size {block_size})"
        );
        // The line holding the block's first byte.
        let i = lines.partition_point(|l| l.0 <= e.decoded_offset) - 1;
        let (start, layer, started, run) = lines[i];
        assert_eq!(
            e.flags & BLOCK_MARKER_RUN != 0,
            run,
            "block {n} (block size {block_size})"
        );
        assert_eq!(
            u64::from(e.first_layer),
            layer,
            "block at {} (block size {block_size})",
            e.decoded_offset
        );
        let at_line_start = start == e.decoded_offset;
        assert_eq!(e.flags & BLOCK_MID_LINE != 0, !at_line_start);
        assert_eq!(
            e.flags & BLOCK_LAYER_START != 0,
            at_line_start && started,
            "block at {} (block size {block_size})",
            e.decoded_offset
        );
    }
}

fn sample(name: &str) -> Vec<u8> {
    std::fs::read(workspace().join("testdata").join(name)).unwrap()
}

#[test]
fn index_agrees_with_the_rule_on_testdata() {
    for name in [
        "prusa_box10_grid.gcode",
        "prusa_cylinder_vase.gcode",
        "prusa_hexnut_relE.gcode",
        "slic3r_pyramid.gcode",
    ] {
        let data = sample(name);
        for bs in [2 << 20, 8192, 1000, 64] {
            check_index(&data, bs);
        }
    }
}

/// The corpus (skipped when absent, unless GCZ_REQUIRE_CORPUS is set): the header's mode for
/// each generator, and the index against the rule at two block sizes.
#[test]
fn index_agrees_with_the_rule_on_the_corpus() {
    let Some(root) = gcz_testkit::corpus("index_agrees_with_the_rule_on_the_corpus") else {
        return;
    };
    let manifest = std::fs::read_to_string(root.join("MANIFEST.tsv")).unwrap();
    let mut seen = 0;
    for row in manifest.lines().skip(1) {
        let f: Vec<&str> = row.split('\t').collect();
        if f.len() < 5 || f[4] == "stl" || f[4] == "bgcode" {
            continue;
        }
        let Ok(data) = std::fs::read(root.join(f[0])) else {
            continue;
        };
        let mode = LayerRule::detect(&data, true).mode;
        // Every PrusaSlicer, Cura and BambuStudio file has markers.
        if ["PrusaSlicer", "Cura_SteamEngine", "BambuStudio"]
            .iter()
            .any(|g| f[2].starts_with(g))
        {
            assert_eq!(mode, LayerMode::Markers, "{}", f[0]);
        }
        if f[2].starts_with("Slic3r 1.3.0") {
            assert_eq!(mode, LayerMode::ZMoves, "{}", f[0]);
        }
        for bs in [2 << 20, 256 << 10] {
            check_index_with(&data, bs, ModelChoice::Verbatim);
        }
        seen += 1;
    }
    assert!(seen > 30, "only {seen} corpus files");
}

/// Long lines around the rule's line limit, cut by small blocks: the index
/// still agrees with the rule (which ignores lines over 4096 bytes).
#[test]
fn long_lines_and_small_blocks() {
    let mut data = b"G28\n".to_vec();
    for (i, len) in [100usize, 4000, 4095, 4096, 4097, 9000].iter().enumerate() {
        let mut l = b";LAYER_CHANGE ".to_vec();
        l.resize(len - 1, b'x');
        l.push(b'\n');
        data.extend_from_slice(&l);
        data.extend_from_slice(format!("G1 Z{}\nG1 X1 E1\n", i + 1).as_bytes());
    }
    let (_, lines) = line_layers(&data);
    // The markers of 100, 4000, 4095 and 4096 bytes count; 4097 and 9000 do not.
    assert_eq!(lines.last().unwrap().1, 4);
    for bs in [10, 100, 1000, 2047, 2048, 4096, 1 << 20] {
        check_index(&data, bs);
    }
}

/// Reads in pieces of the given sizes (cycled), like a pipe.
struct Chunky<'a> {
    data: &'a [u8],
    sizes: Vec<usize>,
    k: usize,
}

impl Read for Chunky<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.sizes[self.k % self.sizes.len()]
            .min(buf.len())
            .min(self.data.len());
        self.k += 1;
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

fn streamed(data: &[u8], opts: &EncodeOptions, sizes: Vec<usize>) -> Vec<u8> {
    let mut out = Vec::new();
    let r = Chunky { data, sizes, k: 0 };
    encode_reader(r, &mut out, opts, Some(data.len() as u64), |_| {}).unwrap();
    out
}

/// The layer rule needs the first 2 MiB before the first block: a file
/// whose only marker lies just inside (or just outside) the window is
/// numbered alike from a buffer and from a reader.
#[test]
fn streaming_encoder_sees_the_probe_window() {
    let probe = gcz_codec::layers::PROBE_BYTES;
    for extra in [-20i64, 0, 20] {
        // The marker line (14 bytes) ends `extra` bytes after the window.
        let target = (probe as i64 + extra - 14) as usize;
        let mut data = b"G1 Z5\n".to_vec();
        let mut z = 0.2;
        while data.len() + 40 < target {
            data.extend_from_slice(format!("G1 X1 Y1 E1\nG1 Z{z:.1}\n").as_bytes());
            z += 0.2;
        }
        data.push(b';');
        data.resize(target - 1, b'p');
        data.push(b'\n');
        data.extend_from_slice(b";LAYER_CHANGE\nG1 X2 E2\n");
        let inside = LayerRule::detect(&data, true).mode == LayerMode::Markers;
        // Verbatim blocks: the layer rule does not depend on the model, and
        // this is faster in a debug build.
        for bs in [2 << 20, 100 << 10] {
            let opts = EncodeOptions {
                block_size: bs,
                model: ModelChoice::Verbatim,
                ..EncodeOptions::default()
            };
            let whole = encode(&data, &opts).unwrap();
            assert_eq!(streamed(&data, &opts, vec![65536]), whole);
            assert_eq!(streamed(&data, &opts, vec![1, 7000, 333]), whole);
            let h = FileHeader::parse(&whole).unwrap();
            assert_eq!(
                mode_from_header_flags(h.flags) == LayerMode::Markers,
                inside
            );
        }
        // A line that ends at the window's last byte is inside.
        if extra <= 0 {
            assert!(inside);
        } else {
            assert!(!inside);
        }
    }
}

fn gcode_line() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(";LAYER_CHANGE\n".to_string()),
        Just(";LAYER:3\n".to_string()),
        Just(";Z:0.4\n".to_string()),
        (0u32..60).prop_map(|z| format!("G1 Z{}\n", z as f64 / 10.0)),
        Just("G1 X1 Y1 E1\n".to_string()),
        Just("G1 X2 Y1\n".to_string()),
        Just("M83\n".to_string()),
        (1usize..300).prop_map(|n| format!(";{}\n", "c".repeat(n))),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any mix of markers, Z moves and extrusions, any block size: the
    /// index agrees with the rule, and the streaming encoder writes the same.
    #[test]
    fn index_and_streaming_agree(
        lines in prop::collection::vec(gcode_line(), 0..200),
        bs in 16usize..3000,
        sizes in prop::collection::vec(1usize..5000, 1..5),
    ) {
        let data = lines.concat().into_bytes();
        check_index(&data, bs);
        let opts = EncodeOptions { block_size: bs, ..EncodeOptions::default() };
        prop_assert_eq!(streamed(&data, &opts, sizes), encode(&data, &opts).unwrap());
    }
}
