//! `gcz info IN.gcz [--json]`: sizes per stream and per block, ratio,
//! layers, generator.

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

pub fn run(a: Args) -> CliResult {
    let data = read_input(&a.input)?;
    let info = gcz_codec::inspect(&data, &Limits::DEFAULT).map_err(|e| codec_error(&a.input, e))?;
    if a.json {
        let s = serde_json::to_string_pretty(&info)
            .map_err(|e| CliError::other(format!("cannot format JSON: {e}")))?;
        println!("{s}");
        return Ok(());
    }
    println!("file:       {}", a.input.display());
    println!("format:     .gcz version {}", info.format_version);
    println!(
        "size:       {} -> {} bytes (ratio {:.2}, {:.2}% of the original)",
        info.original_bytes,
        info.stored_bytes,
        info.ratio,
        100.0 * info.stored_bytes as f64 / info.original_bytes.max(1) as f64
    );
    println!("lines:      {}", info.lines);
    println!("layers:     {}", info.layers);
    println!(
        "generator:  {}",
        info.generator.as_deref().unwrap_or("(not recognised)")
    );
    println!("xxh3:       {}", info.content_xxh3);
    println!("blocks:     {}", info.blocks);
    println!();
    println!(
        "{:<28} {:>12} {:>12} {:>7}",
        "stream", "raw", "stored", "%file"
    );
    for s in &info.streams {
        println!(
            "{:<28} {:>12} {:>12} {:>6.1}%",
            s.name,
            s.raw_bytes,
            s.stored_bytes,
            100.0 * s.stored_bytes as f64 / info.stored_bytes.max(1) as f64
        );
    }
    if !a.no_blocks {
        println!();
        println!(
            "{:>5} {:>10} {:>10} {:>10} {:>9} {:>7} {:>8} {:>9}",
            "block", "offset", "stored", "decoded", "line", "layer", "z", "model"
        );
        for b in &info.block_list {
            println!(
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
        println!("(* = the block starts with that layer's first line)");
    }
    Ok(())
}
