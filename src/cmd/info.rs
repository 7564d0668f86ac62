//! `gcz info IN.gcz [--json]`: sizes per stream and per block, ratio,
//! layers, generator.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

use gcz_codec::Limits;

use super::encode::codec_error;
use crate::util::{read_input, CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// The .gcz file (`-` for standard input).
    pub input: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Leave out the per-block table.
    #[arg(long)]
    pub no_blocks: bool,
}

/// Writes the report; a closed pipe (`gcz info x.gcz | head`) is not an error.
fn emit(text: &str) -> CliResult {
    let mut o = std::io::stdout().lock();
    match o.write_all(text.as_bytes()).and_then(|()| o.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::other(format!("writing standard output: {e}"))),
    }
}

/// The `.bgcode` a bgcode file rebuilds: its blocks and metadata.
fn bgcode_info(out: &mut String, sec: &gcz_codec::bgcode::Section, blocks: bool) {
    use gcz_bgcode::{block_type, compression, encoding};
    let sk = &sec.skeleton;
    let r = sk.report();
    let _ = writeln!(
        out,
        "bgcode:     {} bytes, version {}, {}; {} blocks ({} G-code), {} kept as bytes; skeleton {} bytes stored",
        sec.bgcode_size,
        sk.version,
        if sk.checksum_type == 1 { "CRC32" } else { "no checksum" },
        sk.blocks.len(),
        r.gcode_rebuilt + r.gcode_kept,
        r.gcode_kept + r.other_kept,
        sec.stored_len
    );
    let view = sk.view();
    let pairs = |kind: u16| {
        view.iter()
            .filter(|b| b.kind == kind)
            .filter_map(|b| b.data.as_deref())
            .flat_map(gcz_bgcode::ini_pairs)
            .collect::<Vec<_>>()
    };
    for (kind, title) in [
        (block_type::FILE_METADATA, "file metadata"),
        (block_type::PRINTER_METADATA, "printer metadata"),
        (block_type::PRINT_METADATA, "print metadata"),
    ] {
        let p = pairs(kind);
        if !p.is_empty() {
            let _ = writeln!(out, "{title}:");
            for (k, v) in p {
                let _ = writeln!(out, "  {k} = {v}");
            }
        }
    }
    if !blocks {
        return;
    }
    out.push('\n');
    let _ = writeln!(
        out,
        "{:>5}  {:<17} {:<16} {:<24} {:>10}  stored as",
        "bgcode", "type", "compression", "encoding / image", "content"
    );
    for (i, b) in view.iter().enumerate() {
        let p0 = b
            .params
            .get(..2)
            .map_or(0, |p| u16::from_le_bytes([p[0], p[1]]));
        let params = match b.kind {
            block_type::GCODE => encoding::name(p0).to_string(),
            block_type::THUMBNAIL if b.params.len() == 6 => format!(
                "{} {}x{}",
                ["PNG", "JPG", "QOI"].get(usize::from(p0)).unwrap_or(&"?"),
                u16::from_le_bytes([b.params[2], b.params[3]]),
                u16::from_le_bytes([b.params[4], b.params[5]])
            ),
            _ => if p0 == 0 { "INI" } else { "?" }.to_string(),
        };
        let content = if b.kind == block_type::GCODE {
            b.text_len
        } else {
            b.data.as_ref().map_or(0, |d| d.len() as u64)
        };
        let _ = writeln!(
            out,
            "{:>6}  {:<17} {:<16} {:<24} {:>10}  {}",
            i,
            block_type::name(b.kind),
            compression::name(b.compression),
            params,
            content,
            match (b.kind == block_type::GCODE, b.kept) {
                (true, false) => "text, rebuilt".to_string(),
                (true, true) => format!("text + its {} bytes", b.stored_len.unwrap_or(0)),
                (false, false) => "content, rebuilt".to_string(),
                (false, true) => format!("its {} bytes", b.stored_len.unwrap_or(0)),
            }
        );
    }
    let _ = writeln!(out, "(content: bytes of G-code text, or of decoded data)");
}

pub fn run(a: Args) -> CliResult {
    let mut out = String::new();
    let data = read_input(&a.input)?;
    let info = gcz_codec::inspect(&data, &Limits::DEFAULT).map_err(|e| codec_error(&a.input, e))?;
    if a.json {
        let s = serde_json::to_string_pretty(&info)
            .map_err(|e| CliError::other(format!("cannot format JSON: {e}")))?;
        out.push_str(&s);
        out.push('\n');
        return emit(&out);
    }
    let _ = writeln!(out, "file:       {}", a.input.display());
    let _ = writeln!(out, "format:     .gcz version {}", info.format_version);
    let _ = writeln!(
        out,
        "size:       {} -> {} bytes (ratio {:.2}, {:.2}% of the original)",
        info.original_bytes,
        info.stored_bytes,
        info.ratio,
        100.0 * info.stored_bytes as f64 / info.original_bytes.max(1) as f64
    );
    let _ = writeln!(
        out,
        "level:      {}",
        info.level
            .unwrap_or("(not recorded: written before gcz recorded it)")
    );
    let _ = writeln!(out, "lines:      {}", info.lines);
    let _ = writeln!(
        out,
        "layers:     {} after the start G-code (layer rule: {})",
        info.layers,
        match info.layer_mode {
            "markers" => "slicer layer markers",
            "z-moves" => "moves to a new highest Z",
            _ => "legacy (file written before the header named the rule)",
        }
    );
    let _ = writeln!(
        out,
        "generator:  {}",
        info.generator.as_deref().unwrap_or("(not recognised)")
    );
    let _ = writeln!(out, "xxh3:       {}", info.content_xxh3);
    let _ = writeln!(out, "blocks:     {}", info.blocks);
    if let Some(sec) =
        gcz_codec::read_section(&data, &Limits::DEFAULT).map_err(|e| codec_error(&a.input, e))?
    {
        bgcode_info(&mut out, &sec, !a.no_blocks);
    }
    out.push('\n');
    let _ = writeln!(
        out,
        "{:<28} {:>12} {:>12} {:>7}  coding",
        "stream", "raw", "stored", "%file"
    );
    for s in &info.streams {
        let _ = writeln!(
            out,
            "{:<28} {:>12} {:>12} {:>6.1}%  {}",
            s.name,
            s.raw_bytes,
            s.stored_bytes,
            100.0 * s.stored_bytes as f64 / info.stored_bytes.max(1) as f64,
            s.codings.join("+")
        );
    }
    if !a.no_blocks {
        out.push('\n');
        let _ = writeln!(
            out,
            "{:>5} {:>10} {:>10} {:>10} {:>9} {:>7} {:>8} {:>9}",
            "block", "offset", "stored", "decoded", "line", "layer", "z", "model"
        );
        for b in &info.block_list {
            let _ = writeln!(
                out,
                "{:>5} {:>10} {:>10} {:>10} {:>9} {:>6}{} {:>8} {:>9}",
                b.n,
                b.offset,
                b.stored_bytes,
                b.decoded_bytes,
                b.first_line + 1,
                b.first_layer,
                if b.starts_layer { "*" } else { " " },
                b.first_z.map_or("-".to_string(), |z| format!("{z}")),
                b.model
            );
        }
        let _ = writeln!(out, "(* = the block starts with that layer's first line)");
    }
    emit(&out)
}
