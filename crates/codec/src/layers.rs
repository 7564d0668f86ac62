//! Layer tracking for the block index. Layers only feed the index (where a
//! reader can seek); they never affect what the decoder reproduces, so a
//! wrong guess costs seek precision, never correctness.
//!
//! A layer starts at a slicer layer marker (`;LAYER_CHANGE`, `;LAYER:n`,
//! `; layer n`, `;LAYER_START`) when the file has them; in a file without
//! markers, at a `G0`/`G1` move to a Z above every Z seen so far.

/// Tracks the current layer and its Z, line by line.
#[derive(Debug, Clone, Default)]
pub struct LayerTracker {
    /// Current layer number (0 before the first layer change).
    pub layer: u64,
    /// Z of the current layer (NaN until one is known).
    pub z: f64,
    max_z: f64,
    markers: bool,
    pending_marker: bool,
}

fn is_marker(line: &[u8]) -> bool {
    let t = trim_start(line);
    let Some(rest) = t.strip_prefix(b";") else {
        return false;
    };
    let rest = trim_start(rest);
    rest.starts_with(b"LAYER_CHANGE")
        || rest.starts_with(b"LAYER:")
        || rest.starts_with(b"LAYER_START")
        || (rest.len() > 6 && rest[..6].eq_ignore_ascii_case(b"layer ") && rest[6].is_ascii_digit())
}

fn trim_start(s: &[u8]) -> &[u8] {
    let i = s
        .iter()
        .position(|&c| c != b' ' && c != b'\t')
        .unwrap_or(s.len());
    &s[i..]
}

/// The Z word of a `G0`/`G1` line, if any.
fn move_z(line: &[u8]) -> Option<f64> {
    let t = trim_start(line);
    let t = if t.first().is_some_and(|c| *c == b'N' || *c == b'n') {
        let i = t.iter().position(|c| *c == b' ').unwrap_or(t.len());
        trim_start(&t[i..])
    } else {
        t
    };
    let code = t.get(..2)?;
    if !code[0].eq_ignore_ascii_case(&b'G') {
        return None;
    }
    let rest = &t[1..];
    let n = rest.iter().take_while(|c| c.is_ascii_digit()).count();
    if !(rest[..n] == *b"0" || rest[..n] == *b"1" || rest[..n] == *b"00" || rest[..n] == *b"01") {
        return None;
    }
    let body = &rest[n..];
    let body = &body[..body.iter().position(|c| *c == b';').unwrap_or(body.len())];
    let i = body.iter().position(|c| *c == b'Z' || *c == b'z')?;
    let v = &body[i + 1..];
    let e = v
        .iter()
        .position(|c| !(c.is_ascii_digit() || *c == b'.' || *c == b'-' || *c == b'+'))
        .unwrap_or(v.len());
    std::str::from_utf8(&v[..e]).ok()?.parse::<f64>().ok()
}

impl LayerTracker {
    pub fn new() -> Self {
        LayerTracker {
            layer: 0,
            z: f64::NAN,
            max_z: f64::NEG_INFINITY,
            markers: false,
            pending_marker: false,
        }
    }

    /// True if `line` (a whole line, with or without its ending) starts a new layer.
    pub fn starts_layer(&self, line: &[u8]) -> bool {
        if is_marker(line) {
            return true;
        }
        if self.markers {
            return false;
        }
        matches!(move_z(line), Some(z) if z > self.max_z + 1e-9 && self.layer_z_ok(z))
    }

    fn layer_z_ok(&self, z: f64) -> bool {
        z.is_finite()
    }

    /// Advances over one whole line.
    pub fn feed(&mut self, line: &[u8]) {
        if is_marker(line) {
            self.markers = true;
            self.layer += 1;
            self.pending_marker = true;
            return;
        }
        if let Some(z) = move_z(line) {
            if self.markers {
                if self.pending_marker {
                    self.z = z;
                    self.pending_marker = false;
                }
            } else if z > self.max_z + 1e-9 && z.is_finite() {
                self.layer += 1;
                self.z = z;
            }
            if z > self.max_z {
                self.max_z = z;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn z_and_markers() {
        let mut t = LayerTracker::new();
        assert!(t.starts_layer(b"G1 Z0.2 F300"));
        t.feed(b"G1 Z0.2 F300");
        assert_eq!((t.layer, t.z), (1, 0.2));
        assert!(!t.starts_layer(b"G1 X1 Y2 E3"));
        assert!(!t.starts_layer(b"G1 Z0.2"));
        assert!(t.starts_layer(b"G0 Z0.4 ; up"));
        let mut t = LayerTracker::new();
        for l in [
            ";LAYER_CHANGE",
            ";Z:0.2",
            "G1 Z.2 F7800",
            "G1 Z.6",
            "G1 Z.2",
            ";LAYER_CHANGE",
            "G1 Z.4",
        ] {
            t.feed(l.as_bytes());
        }
        assert_eq!((t.layer, t.z), (2, 0.4));
        assert!(!t.starts_layer(b"G1 Z5"));
        assert!(t.starts_layer(b";LAYER:3"));
        assert!(move_z(b"M104 Z1").is_none());
        assert_eq!(move_z(b"N12 G1 Z1.5*33"), Some(1.5));
    }
}
