//! `gcz verify IN.gcz`: decode and check every checksum without writing.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use gcz_codec::Limits;

use super::encode::codec_error;
use crate::util::{CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// The .gcz files to check (`-` for standard input).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Print nothing on success.
    #[arg(short, long)]
    pub quiet: bool,
}

fn verify_one(p: &Path, quiet: bool) -> CliResult {
    let r: Box<dyn io::Read> = if p == Path::new("-") {
        Box::new(io::BufReader::new(io::stdin().lock()))
    } else {
        Box::new(io::BufReader::with_capacity(
            1 << 16,
            fs::File::open(p)
                .map_err(|e| CliError::other(format!("cannot open {}: {e}", p.display())))?,
        ))
    };
    // Two threads, as `gcz decode` by default.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(2));
    let st = gcz_codec::decode_to_threads(r, io::sink(), &Limits::DEFAULT, threads, |_| {})
        .map_err(|e| codec_error(p, e))?;
    if !quiet {
        println!(
            "{}: OK ({} bytes in {} blocks)",
            p.display(),
            st.original_size,
            st.blocks
        );
    }
    Ok(())
}

pub fn run(a: Args) -> CliResult {
    let mut first: Option<CliError> = None;
    for p in &a.inputs {
        if let Err(e) = verify_one(p, a.quiet) {
            if first.is_some() {
                eprintln!("gcz: {e}");
            } else {
                first = Some(e);
            }
        }
    }
    first.map_or(Ok(()), Err)
}
