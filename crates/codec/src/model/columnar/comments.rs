//! Comments the model reads: the comment keys whose number is coded as a
//! number (`;WIDTH:0.45`), and what the predictor takes from comments
//! (feature type, line width and height).

use super::*;

/// Number slots: the letters `A`..`Z` (0..26), then (model 2) the numbers
/// of the comment keys in [`COMMENT_KEYS`] (26..32).
pub(super) const NL: usize = 32;

/// Comment keys whose number model 2 codes as a number (`;WIDTH:0.45`,
/// `; LINE_WIDTH: 0.42`), in pseudo-letter order, and what the extrusion
/// predictor takes from them (1 width, 2 height, 0 nothing).
pub(super) const COMMENT_KEYS: [(&[u8], u8); 6] = [
    (b"WIDTH", 1),
    (b"HEIGHT", 2),
    (b"LINE_WIDTH", 1),
    (b"LAYER_HEIGHT", 2),
    (b"Z", 0),
    (b"Z_HEIGHT", 0),
];

/// The comment key index and the offset of the number's text, if comment
/// `c` is `;`, an optional space, a key of [`COMMENT_KEYS`], `:`, an
/// optional space and one number that ends the comment.
pub(super) fn comment_number(c: &[u8]) -> Option<(usize, usize)> {
    let mut i = 1;
    if c.get(i) == Some(&b' ') {
        i += 1;
    }
    let colon = i + memchr::memchr(b':', c.get(i..)?)?;
    let key = &c[i..colon];
    let ki = COMMENT_KEYS.iter().position(|(k, _)| *k == key)?;
    let mut at = colon + 1;
    if c.get(at) == Some(&b' ') {
        at += 1;
    }
    let (_, used) = Number::parse(c.get(at..)?)?;
    (c.first() == Some(&b';') && used > 0 && at + used == c.len()).then_some((ki, at))
}

/// The byte naming number slot `li` in the number format stream: `A`..`Z`,
/// then `a`.. for the comment keys.
pub(super) fn letter_byte(li: usize) -> u8 {
    if li < 26 {
        b'A' + li as u8
    } else {
        b'a' + (li - 26) as u8
    }
}

/// `1 - pi/4`: a line of width w and height h has the cross-section
/// `h * (w - h * AREA_K)` (rectangle with half-round sides).
pub(super) const AREA_K: f64 = 0.214_601_836_602_551_72;

/// The decimal number `b` (Rust's correctly rounded `f64` parse), 0 if it is
/// not one.
pub(super) fn parse_f64(b: &[u8]) -> f64 {
    std::str::from_utf8(b)
        .ok()
        .and_then(|t| t.parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .unwrap_or(0.0)
}

impl Predictor {
    #[inline]
    pub(super) fn comment(&mut self, c: &[u8]) {
        let body = c.strip_prefix(b";").unwrap_or(c);
        let body = body.strip_prefix(b" ").unwrap_or(body);
        if body.starts_with(b"TYPE:") || body.starts_with(b"FEATURE:") {
            let h = body
                .iter()
                .fold(0u32, |h, &b| h.wrapping_mul(31).wrapping_add(u32::from(b)));
            self.feature = (h as usize) % FEATURES;
            self.typed = true;
        } else if let Some(v) = body.strip_prefix(b"WIDTH:") {
            self.width = parse_f64(v);
            self.set_area();
        } else if let Some(v) = body.strip_prefix(b"HEIGHT:") {
            self.height = parse_f64(v);
            self.set_area();
        } else if self.v2 {
            if let Some(v) = body.strip_prefix(b"LINE_WIDTH:") {
                self.width = parse_f64(v.strip_prefix(b" ").unwrap_or(v));
                self.set_area();
            } else if let Some(v) = body.strip_prefix(b"LAYER_HEIGHT:") {
                self.height = parse_f64(v.strip_prefix(b" ").unwrap_or(v));
                self.set_area();
            }
        }
    }

    /// A number `v` of comment key `ki` (model 2).
    #[inline]
    pub(super) fn comment_value(&mut self, ki: usize, v: i64) {
        let x = v as f64 / self.key_unit[ki];
        match COMMENT_KEYS[ki].1 {
            1 => self.width = if x.is_finite() { x } else { 0.0 },
            2 => self.height = if x.is_finite() { x } else { 0.0 },
            _ => return,
        }
        self.set_area();
    }

    #[inline]
    pub(super) fn set_area(&mut self) {
        let a = self.width - self.height * AREA_K;
        self.area = if a.is_finite() && a > 1e-6 { a } else { 1.0 };
    }
}
