//! `gcz render`: draw a plan (a directory with paths.txt and corners.txt,
//! and metrics.json when `gcz plan -o` wrote it) as pictures a person can
//! read alone: one layer as SVG, or every layer as one HTML page with a
//! layer slider (`--all`). See gcz_planner::svg and gcz_planner::html.

use crate::util::{read_input, write_output, CliError, CliResult};
use gcz_planner::svg::RenderOptions;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// Directory holding paths.txt and corners.txt (as written by `gcz plan -o`
    /// or `gcz to-paths -o`); its metrics.json, if any, names the algorithm
    /// and the bed.
    dir: PathBuf,
    /// Layer number, counted from 1 (SVG of one layer).
    #[arg(long, default_value_t = 1, conflicts_with = "all")]
    layer: usize,
    /// Every layer as one self-contained HTML page with a layer slider.
    #[arg(long)]
    all: bool,
    /// Frame the pictures by the printer's bed (from metrics.json's
    /// placement) instead of the part, draw its outline, and label the
    /// axes in the printer's coordinates (those of plan.gcode).
    #[arg(long)]
    bed: bool,
    /// Output file (`-` for standard output): SVG, or HTML with --all.
    #[arg(short, long, default_value = "-")]
    output: PathBuf,
    /// Overwrite an existing output file.
    #[arg(short, long)]
    force: bool,
}

type Bed = Option<(([f64; 2], [f64; 2]), [f64; 2])>;

/// The title's algorithm and, with `want_bed`, the bed rectangle (in the
/// plan's own coordinates) and the placement's shift, from metrics.json.
fn metrics(dir: &Path, want_bed: bool) -> CliResult<(Option<String>, Bed)> {
    let p = dir.join("metrics.json");
    if !p.is_file() {
        if want_bed {
            return Err(CliError::input(format!(
                "--bed needs {} (written by gcz plan -o with G-code), which is missing",
                p.display()
            )));
        }
        return Ok((None, None));
    }
    let bytes = read_input(&p)?;
    let v: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| CliError::input(format!("{}: {e}", p.display())))?;
    let alg = v["report"]["algorithm"].as_str().map(str::to_string);
    let bed = if want_bed {
        let pl = &v["placement"];
        let num = |x: &serde_json::Value| x.as_f64().filter(|f| f.is_finite());
        match (
            num(&pl["bed"][0]),
            num(&pl["bed"][1]),
            num(&pl["shift"][0]),
            num(&pl["shift"][1]),
        ) {
            (Some(w), Some(h), Some(sx), Some(sy)) if w > 0.0 && h > 0.0 => {
                Some((([-sx, -sy], [w - sx, h - sy]), [sx, sy]))
            }
            _ => {
                return Err(CliError::input(format!(
                    "--bed: {} has no placement (bed and shift); the plan was made without G-code",
                    p.display()
                )))
            }
        }
    } else {
        None
    };
    Ok((alg, bed))
}

pub fn run(a: Args) -> CliResult {
    let paths = read_input(&a.dir.join("paths.txt"))?;
    let corners = read_input(&a.dir.join("corners.txt"))?;
    let pf = gcz_paths::PathFile::read(&paths, &corners)
        .map_err(|e| CliError::input(format!("{}: {e}", a.dir.display())))?;
    if a.layer == 0 {
        return Err(CliError::input("--layer counts from 1"));
    }
    let (algorithm, bed) = metrics(&a.dir, a.bed)?;
    let file = a
        .dir
        .canonicalize()
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| a.dir.display().to_string());
    let opts = RenderOptions {
        file,
        algorithm,
        bed: bed.map(|b| b.0),
        axis_shift: bed.map_or([0.0; 2], |b| b.1),
    };
    if a.all {
        let page = gcz_planner::html::render_html(&pf, &opts)
            .map_err(|e| CliError::input(e.to_string()))?;
        if let Some(n) = &page.note {
            eprintln!("gcz render: note: {n}");
        }
        return write_output(&a.output, a.force, page.html.as_bytes());
    }
    let svg = gcz_planner::svg::render_layer_with(&pf, a.layer - 1, &opts)
        .map_err(|e| CliError::input(e.to_string()))?;
    write_output(&a.output, a.force, svg.as_bytes())
}
