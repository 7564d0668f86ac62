//! `gcz render`: draw one layer of a plan (a directory with paths.txt and
//! corners.txt) as SVG: cell walls, the path in order (blue -> red), fast
//! travels dashed, U-turns circled.

use crate::util::{read_input, write_output, CliError, CliResult};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Directory holding paths.txt and corners.txt (as written by `gcz plan -o`).
    dir: PathBuf,
    /// Layer number, counted from 1.
    #[arg(long, default_value_t = 1)]
    layer: usize,
    /// Output SVG file (`-` for standard output).
    #[arg(short, long, default_value = "-")]
    output: PathBuf,
    /// Overwrite an existing output file.
    #[arg(short, long)]
    force: bool,
}

pub fn run(a: Args) -> CliResult {
    let paths = read_input(&a.dir.join("paths.txt"))?;
    let corners = read_input(&a.dir.join("corners.txt"))?;
    let pf = gcz_paths::PathFile::read(&paths, &corners)
        .map_err(|e| CliError::input(format!("{}: {e}", a.dir.display())))?;
    if a.layer == 0 {
        return Err(CliError::input("--layer counts from 1"));
    }
    let svg = gcz_planner::svg::render_layer(&pf, a.layer - 1)
        .map_err(|e| CliError::input(e.to_string()))?;
    write_output(&a.output, a.force, svg.as_bytes())
}
