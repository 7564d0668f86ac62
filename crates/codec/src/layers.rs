//! Layers for the block index (FORMAT.md section 6). The rule itself lives
//! in [`gcz_gcode::layers`] (one numbering for every gcz tool); this module
//! re-exports it and maps its [`LayerMode`] to the file header's layer bits
//! (FORMAT.md section 2).
//!
//! Layers only feed the index (where a reader can seek); they never affect
//! what the decoder reproduces, so a wrong guess costs seek precision, never
//! correctness.

pub use gcz_gcode::layers::{
    is_marker, move_z, z_comment, LayerMode, LayerRule, LayerTracker, Probe, MAX_RULE_LINE,
    PROBE_BYTES,
};

use crate::container::{
    BLOCK_MARKER_RUN, HEADER_LAYERS_MARKERS, HEADER_LAYERS_MASK, HEADER_LAYERS_Z,
};

/// The layer mode a file header's `flags` name. Bits 0-1: 0 = a file written
/// before the layer bits ([`LayerMode::Legacy`]), 1 = markers, 2 = Z moves;
/// 3 is reserved and read as legacy (whose seeking guesses the state).
pub fn mode_from_header_flags(flags: u16) -> LayerMode {
    match flags & HEADER_LAYERS_MASK {
        HEADER_LAYERS_MARKERS => LayerMode::Markers,
        HEADER_LAYERS_Z => LayerMode::ZMoves,
        _ => LayerMode::Legacy,
    }
}

/// The header `flags` bits for a mode (0 for legacy).
pub fn header_flags_for(mode: LayerMode) -> u16 {
    match mode {
        LayerMode::Markers => HEADER_LAYERS_MARKERS,
        LayerMode::ZMoves => HEADER_LAYERS_Z,
        LayerMode::Legacy => 0,
    }
}

/// The name `gcz info` shows for a mode.
pub fn mode_name(mode: LayerMode) -> &'static str {
    match mode {
        LayerMode::Markers => "markers",
        LayerMode::ZMoves => "z-moves",
        LayerMode::Legacy => "legacy",
    }
}

/// Runs the rule over one decoded block of a file in marker or Z mode,
/// from the state the block's index entry gives (`first_layer`, `first_z`;
/// exact in these modes, see [`LayerTracker::resume`]) and its flags
/// (`MARKER_RUN`). `decoded_offset` is the block's offset in the decoded
/// file. The block's first line is not
/// looked at: whether it starts a layer is the block's `LAYER_START` flag,
/// and it may be the continuation of a line cut by the block before
/// (`MID_LINE`). Returns the offsets (in the block) of the other lines that
/// start layers, and the tracker after the block's last line.
///
/// In Z mode a block with `first_layer == 0` needs the file's `layer1_at`
/// in `rule` (see [`Probe`]).
pub fn scan_block(
    rule: LayerRule,
    first_layer: u64,
    first_z: f64,
    flags: u32,
    decoded_offset: u64,
    data: &[u8],
) -> (Vec<usize>, LayerTracker) {
    let mut t = LayerTracker::resume(rule, first_layer, first_z)
        .with_marker_run(flags & BLOCK_MARKER_RUN != 0);
    let mut starts = Vec::new();
    let mut pos = match memchr::memchr(b'\n', data) {
        Some(i) => i + 1,
        None => data.len(),
    };
    while pos < data.len() {
        let end = memchr::memchr(b'\n', &data[pos..]).map_or(data.len(), |i| pos + i + 1);
        if t.feed(decoded_offset + pos as u64, &data[pos..end]) {
            starts.push(pos);
        }
        pos = end;
    }
    (starts, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_bits_round_trip() {
        for m in [LayerMode::Markers, LayerMode::ZMoves, LayerMode::Legacy] {
            assert_eq!(mode_from_header_flags(header_flags_for(m)), m);
        }
        assert_eq!(mode_from_header_flags(0), LayerMode::Legacy);
        assert_eq!(mode_from_header_flags(3), LayerMode::Legacy);
        assert_eq!(mode_from_header_flags(0xFFFD), LayerMode::Markers);
    }

    #[test]
    fn scan_block_skips_the_first_line() {
        // A block that starts with a marker (its LAYER_START line, counted
        // in first_layer = 4): only the second marker is a start inside it.
        let data = b";LAYER_CHANGE\nG1 Z.4\n;LAYER_CHANGE\nG1 Z.6";
        let (s, t) = scan_block(LayerRule::MARKERS, 4, 0.4, BLOCK_MARKER_RUN, 1000, data);
        assert_eq!(s, vec![21]);
        assert_eq!((t.layer(), t.z()), (5, 0.6));
        // A block that starts at ";LAYER_CHANGE" (MARKER_RUN after it):
        // the ";LAYER:4" right after is the same layer change.
        let data = b";LAYER_CHANGE\n;LAYER:4\nG1 Z.4\n;LAYER:5\n";
        let (s, _) = scan_block(LayerRule::MARKERS, 5, 0.4, BLOCK_MARKER_RUN, 0, data);
        assert_eq!(s, vec![30]);
        // Z mode from the block's layer and Z: 0.5 is above 0.4; 0.45 is
        // not above 0.5.
        let z = LayerRule {
            mode: LayerMode::ZMoves,
            layer1_at: Some(3),
        };
        let (s, t) = scan_block(z, 2, 0.4, 0, 1000, b"G1 X1\nG1 Z0.5\nG1 Z0.45\n");
        assert_eq!(s, vec![6]);
        assert_eq!(t.layer(), 3);
        // Layer 0 of a Z-mode file whose layer 1 starts at byte 1009 of the
        // file ("G1 Z5\n" 6 + "M1\n" 3 into the block): the lift to 5 before
        // it is no layer, and Z 0.3 after it is below 2.
        let z = LayerRule {
            mode: LayerMode::ZMoves,
            layer1_at: Some(1009),
        };
        let (s, t) = scan_block(z, 0, f64::NAN, 0, 1000, b"G1 Z5\nM1\nG1 Z2\nG1 Z.3\n");
        assert_eq!(s, vec![9]);
        assert_eq!((t.layer(), t.z()), (1, 2.0));
    }
}
