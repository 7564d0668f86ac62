//! Thumbnails (model 2): a run of base64 lines after a `; thumbnail begin`
//! marker is stored as its image bytes and written back as the same lines.

use super::*;

/// Longest line prefix (`; `) of a thumbnail run.
pub(super) const MAX_THUMB_PREFIX: usize = 16;
/// Widest base64 line of a thumbnail run.
pub(super) const MAX_THUMB_WIDTH: u64 = 1 << 16;

/// The thumbnail image whose base64 lines start at `it` (the line after a
/// `; thumbnail begin` marker), if they can be rebuilt exactly from its
/// bytes: every line is `prefix` + base64 text, `prefix` made of `;` and
/// spaces (starting with `;`), all with the line ending `ending` (`\n` or
/// `\r\n`), every line but the last `width` characters of text, the last
/// at most `width`, and the text the canonical padded base64 of the bytes.
/// Returns the prefix, the width, the number of lines and the bytes.
pub(super) fn thumb_run<'a>(
    mut it: gcz_gcode::Lines<'a>,
    ending: Ending,
) -> Option<(&'a [u8], usize, usize, Vec<u8>)> {
    use base64::Engine as _;
    if ending == Ending::None {
        return None;
    }
    let is_b64 = |b: u8| b.is_ascii_alphanumeric() || b == b'+' || b == b'/' || b == b'=';
    let mut text: Vec<u8> = Vec::new();
    let mut prefix: &[u8] = &[];
    let mut width = 0usize;
    let mut n = 0usize;
    loop {
        let mut look = it.clone();
        let Some(line) = look.next() else { break };
        let t = line.text;
        let plen = t.iter().take_while(|&&b| b == b';' || b == b' ').count();
        let chunk = &t[plen..];
        let ok = line.ending == ending
            && t.first() == Some(&b';')
            && plen <= MAX_THUMB_PREFIX
            && !chunk.is_empty()
            && chunk.iter().all(|&b| is_b64(b))
            && if n == 0 {
                chunk.len() as u64 <= MAX_THUMB_WIDTH
            } else {
                t[..plen] == *prefix && chunk.len() <= width
            };
        if !ok {
            break;
        }
        if n == 0 {
            prefix = &t[..plen];
            width = chunk.len();
        }
        text.extend_from_slice(chunk);
        n += 1;
        it = look;
        // A short line, or the padding complete, ends the image.
        if chunk.len() < width || (chunk.contains(&b'=') && text.len().is_multiple_of(4)) {
            break;
        }
    }
    if n == 0 {
        return None;
    }
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(&text)
        .ok()?;
    // Canonical only: the bytes must give back exactly this text.
    (!bytes.is_empty()
        && base64::engine::general_purpose::STANDARD
            .encode(&bytes)
            .as_bytes()
            == text)
        .then_some((prefix, width, n, bytes))
}

/// Writes thumbnail `bytes` as base64 lines of `width` characters, each
/// after `prefix`, separated by `end` (the last line's end is the
/// shape's), within `limit` output bytes.
pub(super) fn write_thumb(
    bytes: &[u8],
    prefix: &[u8],
    width: usize,
    end: &[u8],
    limit: usize,
    place: Place,
    out: &mut Vec<u8>,
) -> Result<()> {
    use base64::Engine as _;
    let n = bytes.len();
    // Checked before anything is allocated: the text must fit the block.
    let text_len = n.div_ceil(3) * 4;
    let lines = text_len.div_ceil(width);
    let total = text_len + lines * prefix.len() + (lines - 1) * end.len();
    if total > limit.saturating_sub(out.len()) {
        return Err(Error::corrupt(place, "decoded lines exceed the block size"));
    }
    let text = base64::engine::general_purpose::STANDARD.encode(bytes);
    for (i, chunk) in text.as_bytes().chunks(width).enumerate() {
        if i > 0 {
            out.extend_from_slice(end);
        }
        out.extend_from_slice(prefix);
        out.extend_from_slice(chunk);
    }
    Ok(())
}
