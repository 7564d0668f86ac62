//! Line helpers shared by the layer tests (`seek.rs`, `layers_legacy.rs`),
//! written from FORMAT.md section 6, independently of the library.

/// `s` without leading spaces and tabs.
pub fn trim(s: &[u8]) -> &[u8] {
    let i = s
        .iter()
        .position(|c| *c != b' ' && *c != b'\t')
        .unwrap_or(s.len());
    &s[i..]
}

/// Z of a G0/G1 (G00/G01) move, optional `N..` first, before any `;`.
pub fn move_z(line: &[u8]) -> Option<f64> {
    let s = String::from_utf8_lossy(line);
    let mut t = s.trim_start_matches([' ', '\t']);
    if t.starts_with(['N', 'n']) {
        t = t[t.find(' ').unwrap_or(t.len())..].trim_start_matches([' ', '\t']);
    }
    let t = t.split(';').next().unwrap_or("");
    let rest = t.strip_prefix(['G', 'g'])?;
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    if !["0", "1", "00", "01"].contains(&digits.as_str()) {
        return None;
    }
    let body = &rest[digits.len()..];
    let zi = body.find(['Z', 'z'])?;
    let v: String = body[zi + 1..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || ".+-".contains(*c))
        .collect();
    v.parse().ok()
}
