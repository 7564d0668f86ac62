//! Where layers start inside one decoded block.
//!
//! The index gives each block's first layer; a layer that starts inside a
//! block (FORMAT.md section 6: "inside the last block with `first_layer <
//! L`, after the lines of earlier layers") is found by running the
//! encoder's own layer rule ([`gcz_codec::layers::LayerTracker`], the one
//! numbering of `gcz_gcode::layers`) over the block's lines.
//!
//! Files whose header names the rule (marker or Z mode) are exact from the
//! block alone: [`exact_block_layers`] resumes the rule from the block's
//! `first_layer` and `first_z` (in layer 0 of a Z-mode file it also needs
//! where layer 1 starts, which the decoder finds from the file's first 2
//! MiB).
//!
//! The rest of this module is for files written before the header named
//! the rule (layer bits 0, [`LayerRule::LEGACY`]): the encoder fed exactly
//! whole lines, not the continuation piece of a `MID_LINE` block, not a line
//! cut by the block end.
//!
//! The legacy tracker's state at a block start is not stored in the file: whether
//! a layer marker comment was seen earlier (then only markers start layers)
//! and the highest Z so far (files without markers: a move above it starts
//! a layer). For block 0 the state is exact (a fresh tracker). For a later
//! block two seeds are tried, the "markers" seed (a synthetic
//! `;LAYER_CHANGE`) and the "Z" seed (a synthetic `G1 Z<first_z>`: in a file
//! without markers the highest Z so far is the current layer's Z). The one
//! whose count of layer starts agrees with the index (the next block's
//! `first_layer`) wins; without a next entry, the "markers" seed is used if
//! the block has a marker line, else the "Z" seed.

use gcz_codec::container::{BlockHeader, BLOCK_LAYER_START, BLOCK_MID_LINE};
use gcz_codec::layers::{scan_block, LayerRule, LayerTracker};

/// The layer rule applied to one block.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BlockLayers {
    /// Offsets (in the block) of the lines after the first that start a
    /// layer; the k-th starts layer `first_layer + k + 1`.
    pub starts: Vec<usize>,
}

impl BlockLayers {
    /// The layer of the line containing byte `p` of the block.
    pub fn layer_at(&self, first_layer: u64, p: usize) -> u64 {
        first_layer + self.starts.partition_point(|&s| s <= p) as u64
    }
}

/// The layer starts of a block of a marker- or Z-mode file (`rule.mode` is
/// not [`gcz_codec::layers::LayerMode::Legacy`]); exact.
pub fn exact_block_layers(rule: LayerRule, h: &BlockHeader, data: &[u8]) -> BlockLayers {
    BlockLayers {
        starts: scan_block(
            rule,
            h.first_layer,
            h.first_z,
            h.flags,
            h.decoded_offset,
            data,
        )
        .0,
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Seed {
    Fresh,
    Markers,
    Z,
}

fn seeded(seed: Seed, first_z: f64) -> LayerTracker {
    let mut t = LayerTracker::new(LayerRule::LEGACY);
    match seed {
        Seed::Fresh => {}
        Seed::Markers => {
            t.feed(0, b";LAYER_CHANGE\n");
        }
        Seed::Z => {
            if first_z.is_finite() {
                // `{}` prints the shortest text that parses back to the same f64.
                t.feed(0, format!("G1 Z{first_z}\n").as_bytes());
            }
        }
    }
    t
}

/// True unless the line can neither be a marker (first non-blank `;`) nor
/// carry a Z word: such lines leave the tracker's state unchanged.
fn may_matter(line: &[u8]) -> bool {
    let first = line.iter().find(|c| **c != b' ' && **c != b'\t');
    first == Some(&b';') || memchr::memchr2(b'Z', b'z', line).is_some()
}

/// Runs the tracker over the block's fed lines; returns the starts and
/// whether a marker line was seen.
fn scan(data: &[u8], mid_line: bool, seed: Seed, first_z: f64) -> (Vec<usize>, bool) {
    let mut t = seeded(seed, first_z);
    // A tracker that has seen a marker reports only marker lines as starts.
    let probe = seeded(Seed::Markers, f64::NAN);
    let mut starts = Vec::new();
    let mut has_marker = false;
    let mut pos = 0usize;
    let mut k = 0usize;
    while pos < data.len() {
        let (end, whole) = match memchr::memchr(b'\n', &data[pos..]) {
            Some(i) => (pos + i + 1, true),
            None => (data.len(), false),
        };
        let line = &data[pos..end];
        // Fed by the encoder: whole lines, except a continuation piece at the
        // start of a MID_LINE block; an unterminated tail after the first line
        // only occurs at the end of the file, where the encoder feeds it.
        let fed = if k == 0 { whole && !mid_line } else { true };
        // The tracker only reacts to marker comments (`;` first) and to moves
        // with a Z word: skip every other line without calling it.
        if fed && may_matter(line) {
            if probe.starts_layer(0, line) {
                has_marker = true;
            }
            if t.feed(0, line) && k > 0 {
                starts.push(pos);
            }
        }
        pos = end;
        k += 1;
    }
    (starts, has_marker)
}

/// True if a line of the block that the encoder fed is a layer marker. Fast:
/// a substring search for `ayer`/`AYER` first (so `;LAYER...`, `; layer n`,
/// `; Layer n`; a mixed-case `; lAyEr n` is missed), then the encoder's
/// test on the lines that contain it.
pub fn has_marker(data: &[u8], mid_line: bool) -> bool {
    let probe = seeded(Seed::Markers, f64::NAN);
    let skip = if mid_line {
        memchr::memchr(b'\n', data).map_or(data.len(), |i| i + 1)
    } else {
        0
    };
    let body = &data[skip..];
    for pat in [&b"ayer"[..], b"AYER"] {
        for hit in memchr::memmem::find_iter(body, pat) {
            let s = memchr::memrchr(b'\n', &body[..hit]).map_or(0, |i| i + 1);
            let e = memchr::memchr(b'\n', &body[hit..]).map_or(body.len(), |i| hit + i + 1);
            if probe.starts_layer(0, &body[s..e]) {
                return true;
            }
        }
    }
    false
}

/// Finds the layer starts of a decoded block. `markers_before`: whether a
/// marker line occurs before the block, when the decoder knows it (it read
/// the file from the start); then the tracker state is exact. Otherwise
/// `expected`, the number of starts after the first line that the index
/// implies (from the next block's entry), picks the seed.
pub fn block_layers(
    h: &BlockHeader,
    data: &[u8],
    markers_before: Option<bool>,
    expected: Option<u64>,
) -> BlockLayers {
    let mid = h.flags & BLOCK_MID_LINE != 0;
    if h.n == 0 {
        return BlockLayers {
            starts: scan(data, mid, Seed::Fresh, f64::NAN).0,
        };
    }
    match markers_before {
        Some(true) => {
            return BlockLayers {
                starts: scan(data, mid, Seed::Markers, h.first_z).0,
            }
        }
        // Before any marker the file is read as one without markers: the
        // highest Z so far is the current layer's Z (none in layer 0).
        Some(false) => {
            let z = if h.first_layer == 0 {
                f64::NAN
            } else {
                h.first_z
            };
            return BlockLayers {
                starts: scan(data, mid, Seed::Z, z).0,
            };
        }
        None => {}
    }
    let (m, has_marker) = scan(data, mid, Seed::Markers, h.first_z);
    let (z, _) = scan(data, mid, Seed::Z, h.first_z);
    let (pref, other) = if has_marker { (m, z) } else { (z, m) };
    let starts = match expected {
        Some(e) if pref.len() as u64 != e && other.len() as u64 == e => other,
        _ => pref,
    };
    BlockLayers { starts }
}

/// Which tracker state at the block start the index confirms: `Some(true)`
/// if only the "markers" seed gives `expected` layer starts, `Some(false)`
/// if only the "Z" seed does, `None` if both or neither do.
pub fn confirmed_seed(h: &BlockHeader, data: &[u8], expected: u64) -> Option<bool> {
    let mid = h.flags & BLOCK_MID_LINE != 0;
    let m = scan(data, mid, Seed::Markers, h.first_z).0.len() as u64 == expected;
    let z = if h.first_layer == 0 {
        f64::NAN
    } else {
        h.first_z
    };
    let zz = scan(data, mid, Seed::Z, z).0.len() as u64 == expected;
    match (m, zz) {
        (true, false) => Some(true),
        (false, true) => Some(false),
        _ => None,
    }
}

/// The number of layer starts after the first line of a block whose entry
/// has `first_layer`, given the next block's `first_layer` and flags.
pub fn expected_starts(first_layer: u64, next_first_layer: u64, next_flags: u32) -> Option<u64> {
    let starts_next = u64::from(next_flags & BLOCK_LAYER_START != 0);
    next_first_layer
        .checked_sub(first_layer)
        .and_then(|d| d.checked_sub(starts_next))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(n: u64, first_layer: u64, first_z: f64, flags: u32) -> BlockHeader {
        BlockHeader {
            n,
            decoded_offset: 0,
            decoded_size: 0,
            first_line: 0,
            lines: 0,
            first_layer,
            first_z,
            flags,
            model: 0,
            streams: vec![],
            xxh3: 0,
        }
    }

    #[test]
    fn z_hops_do_not_start_layers_in_marker_files() {
        let data = b"G1 X1\nG1 Z0.8\nG1 Z0.2\n;LAYER_CHANGE\nG1 Z0.4\nG1 X2";
        let l = block_layers(&header(3, 5, 0.2, 0), data, None, None);
        assert_eq!(l.starts, vec![22]);
        assert_eq!(l.layer_at(5, 0), 5);
        assert_eq!(l.layer_at(5, 21), 5);
        assert_eq!(l.layer_at(5, 22), 6);
        assert_eq!(l.layer_at(5, data.len()), 6);
    }

    #[test]
    fn z_moves_start_layers_without_markers() {
        let data = b"G1 X1 Z0.4\nG1 Z0.3\nG1 Z0.6\nG1 X2\n";
        let l = block_layers(&header(2, 3, 0.4, 0), data, None, None);
        assert_eq!(l.starts, vec![19]);
        // Block 0 starts from a fresh tracker: the first Z move is layer 1.
        let l0 = block_layers(
            &header(0, 0, f64::NAN, 0),
            b"M83\nG1 Z0.2\nG1 Z0.4\n",
            None,
            None,
        );
        assert_eq!(l0.starts, vec![4, 12]);
    }

    #[test]
    fn expected_count_picks_the_seed() {
        // A block without markers in a file that has them: the Z seed would
        // see a layer at the Z hop; the index says there is none.
        let data = b"G1 X1\nG1 Z9\nG1 X2\n";
        let h = header(4, 7, 0.2, 0);
        assert_eq!(block_layers(&h, data, None, None).starts, vec![6]);
        assert!(block_layers(&h, data, None, Some(0)).starts.is_empty());
        assert_eq!(expected_starts(7, 8, BLOCK_LAYER_START), Some(0));
        assert_eq!(expected_starts(7, 9, 0), Some(2));
        assert_eq!(expected_starts(7, 6, 0), None);
        // Known state wins over the guess.
        assert_eq!(
            block_layers(&h, data, Some(true), None).starts,
            Vec::<usize>::new()
        );
        assert_eq!(block_layers(&h, data, Some(false), Some(0)).starts, vec![6]);
        assert!(has_marker(b"G1 X1\n; Layer 3\n", false));
        assert!(has_marker(b"G1\n  ;LAYER:3", false));
        assert!(!has_marker(b";LAYER_CHANGE\nG1\n", true));
        assert!(!has_marker(b"; layers: 30\nM117 LAYER\n", false));
    }

    #[test]
    fn mid_line_piece_is_not_a_start() {
        // The continuation piece is not fed: its marker text does not make
        // this look like a marker file, so the Z move starts a layer.
        let data = b";LAYER_CHANGE\nG1 Z5\n";
        let l = block_layers(&header(1, 1, 0.2, BLOCK_MID_LINE), data, None, None);
        assert_eq!(l.starts, vec![14]);
        let l = block_layers(&header(1, 1, 0.2, 0), data, None, None);
        assert!(l.starts.is_empty());
    }
}
