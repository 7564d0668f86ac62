//! `gcz convert IN -o OUT`: Prusa binary G-code to plain G-code and back.
//!
//! A `.bgcode` input (`GCDE` magic) is written as plain G-code, as
//! libbgcode's binary-to-ascii writes it; a plain G-code input is written as
//! a `.bgcode` with PrusaSlicer's default parameters (heatshrink 12/4 over
//! MeatPack with comments, deflate slicer metadata, CRC32).

use std::io::Write;
use std::path::PathBuf;

use crate::util::{read_input, show, AtomicOutput, CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// A .bgcode or a plain G-code file (`-` for standard input).
    pub input: PathBuf,
    /// The output (`-` for standard output).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Overwrite an existing output.
    #[arg(short, long)]
    pub force: bool,
}

pub fn run(a: Args) -> CliResult {
    let data = read_input(&a.input)?;
    let out_bytes = if gcz_bgcode::is_bgcode(&data) {
        let (sk, text) = gcz_bgcode::split(&data)
            .map_err(|e| CliError::input(format!("{}: {e}", show(&a.input))))?;
        gcz_bgcode::ascii::to_ascii(&sk, &text)
            .map_err(|e| CliError::input(format!("{}: {e}", show(&a.input))))?
    } else {
        gcz_bgcode::write::from_gcode(&data, &gcz_bgcode::Config::default())
    };
    let mut out = AtomicOutput::create(&a.output, a.force)?;
    out.write_all(&out_bytes)
        .and_then(|()| out.flush())
        .map_err(|e| CliError::other(format!("writing {}: {e}", show(&a.output))))?;
    out.commit()
}
