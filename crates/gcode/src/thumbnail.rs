//! Recognizing slicer thumbnail block markers (`; thumbnail begin 16x16 123`).

use nom::{
    branch::alt,
    bytes::complete::{tag, take_while, take_while1},
    character::complete::{char, space0, space1, u32 as dec_u32, u64 as dec_u64},
    combinator::{all_consuming, map, opt, recognize},
    sequence::preceded,
    IResult, Parser as _,
};

/// A thumbnail block marker line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThumbnailMarker<'a> {
    /// `; thumbnail begin WxH LEN` (PrusaSlicer, Cura plugin, Bambu, OrcaSlicer),
    /// also `; thumbnail_JPG begin ...` / `; thumbnail_QOI begin ...`.
    Begin {
        /// Format suffix after `thumbnail`: `b""` (PNG), `b"_JPG"`, `b"_QOI"`, ...
        format: &'a [u8],
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// Length in bytes of the base64 text that follows.
        size: u64,
    },
    /// `; thumbnail end` (or `; thumbnail_JPG end`, ...).
    End {
        /// Format suffix, as in [`ThumbnailMarker::Begin`].
        format: &'a [u8],
    },
}

fn marker(i: &[u8]) -> IResult<&[u8], ThumbnailMarker<'_>> {
    let (i, _) = (char(';'), space0, tag(&b"thumbnail"[..])).parse(i)?;
    let (i, format) = recognize(opt(preceded(
        char('_'),
        take_while1(|c: u8| c.is_ascii_alphanumeric()),
    )))
    .parse(i)?;
    let (i, _) = space1(i)?;
    let begin = map(
        (
            tag(&b"begin"[..]),
            space1,
            dec_u32,
            char('x'),
            dec_u32,
            space1,
            dec_u64,
        ),
        move |(_, _, width, _, height, _, size)| ThumbnailMarker::Begin {
            format,
            width,
            height,
            size,
        },
    );
    let end = map(tag(&b"end"[..]), move |_| ThumbnailMarker::End { format });
    let (i, m) = alt((begin, end)).parse(i)?;
    let (i, _) = take_while(|c: u8| c == b' ' || c == b'\t' || c == b'\r').parse(i)?;
    Ok((i, m))
}

/// Recognize a thumbnail begin/end marker line (line text without
/// terminator). Everything between a `Begin` and the matching `End` is
/// base64 in `; ` comments; the tokenizer treats all of it as comments.
///
/// ```
/// use gcz_gcode::{thumbnail_marker, ThumbnailMarker};
/// assert_eq!(
///     thumbnail_marker(b"; thumbnail begin 16x16 123"),
///     Some(ThumbnailMarker::Begin { format: b"", width: 16, height: 16, size: 123 })
/// );
/// assert_eq!(thumbnail_marker(b"; thumbnail_JPG end"), Some(ThumbnailMarker::End { format: b"_JPG" }));
/// assert_eq!(thumbnail_marker(b"; thumbnails_format = PNG"), None);
/// ```
pub fn thumbnail_marker(text: &[u8]) -> Option<ThumbnailMarker<'_>> {
    if text.len() > 200 || !text.starts_with(b";") {
        return None;
    }
    all_consuming(marker).parse(text).ok().map(|(_, m)| m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markers() {
        assert_eq!(
            thumbnail_marker(b";thumbnail begin 220x124 6448  "),
            Some(ThumbnailMarker::Begin {
                format: b"",
                width: 220,
                height: 124,
                size: 6448
            })
        );
        assert_eq!(
            thumbnail_marker(b"; thumbnail_QOI begin 300x300 1"),
            Some(ThumbnailMarker::Begin {
                format: b"_QOI",
                width: 300,
                height: 300,
                size: 1
            })
        );
        assert_eq!(
            thumbnail_marker(b"; thumbnail end"),
            Some(ThumbnailMarker::End { format: b"" })
        );
        for no in [
            &b"; thumbnail begin 16x16"[..],
            b"; thumbnail begin 16x16 12 extra",
            b"; thumbnail_size = 96x96,300x300",
            b"; THUMBNAIL_BLOCK_START",
            b"G1 X1",
            b"; thumbnail begin 99999999999x1 2",
            b"",
        ] {
            assert_eq!(
                thumbnail_marker(no),
                None,
                "{}",
                String::from_utf8_lossy(no)
            );
        }
    }
}
