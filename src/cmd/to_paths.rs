//! `gcz to-paths IN -o DIR`: G-code -> DIR/paths.txt + DIR/corners.txt.

use std::fs;
use std::path::{Path, PathBuf};

use gcz_paths::{gcode_to_paths_streaming, ConvertError, ConvertOptions, ConvertReport};

use crate::util::{read_input, show, AtomicOutput, CliError, CliResult};

#[derive(clap::Args)]
#[command(after_help = "\
Extrusion moves become path edges, each run of moves without extrusion a `G`
travel; retractions and other commands are dropped (counted on stderr), and
so are start-code purge lines printed before the file sets Z (after G28,
G29 or G80), at z <= 0, or descending onto the bed before the first layer.
Coordinates keep the G-code's text (X10.50 stays 10.50).

Examples:
  gcz to-paths part.gcode -o part/          # part/paths.txt, part/corners.txt
  cat part.gcode | gcz to-paths - -o part/ -f
  gcz to-paths vase.gcode -o vase/ --flatten  # spiral vase -> flat layers
  gcz to-paths arcs.gcode -o arcs/ --linearize-arcs --arc-tolerance 0.005

Exit code 2 for input the format cannot hold (non-planar, arcs, no extrusion,
binary .bgcode); nothing is written then.")]
pub struct Args {
    /// G-code file (`-` for standard input).
    pub input: PathBuf,
    /// Output directory (created if missing) for paths.txt and corners.txt.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Overwrite existing paths.txt / corners.txt.
    #[arg(short, long)]
    pub force: bool,
    /// Spiral vase / non-planar extrusion: put moves that change Z into flat
    /// layers (a new layer each time the start Z has risen by the layer
    /// height) instead of refusing the file.
    #[arg(long)]
    pub flatten: bool,
    /// Layer height used by --flatten, mm (default: the last flat layer's height).
    #[arg(long, value_name = "MM", requires = "flatten")]
    pub flatten_step: Option<f64>,
    /// Cut extruding G2/G3 arcs into straight chords instead of refusing the file.
    #[arg(long)]
    pub linearize_arcs: bool,
    /// Largest distance between an arc and its chords, mm.
    #[arg(
        long,
        value_name = "MM",
        default_value_t = 0.01,
        requires = "linearize_arcs"
    )]
    pub arc_tolerance: f64,
    /// Ignore `;GCZ_NODES:` comments (node numbers left by `gcz from-paths`).
    #[arg(long)]
    pub ignore_node_comments: bool,
    /// Print nothing on success.
    #[arg(short, long)]
    pub quiet: bool,
}

fn summary(r: &ConvertReport) -> String {
    let mut s = format!(
        "{} layers ({} written as 2.5D lines), {} extrusion moves kept as edges",
        r.layers, r.repeat_layers, r.extrusion_moves
    );
    if r.arcs_linearized > 0 {
        s += &format!(
            " ({} arcs cut into {} chords)",
            r.arcs_linearized, r.arc_chords
        );
    }
    if r.flattened_moves > 0 {
        s += &format!(", {} Z-changing extrusions flattened", r.flattened_moves);
    }
    s += &format!(
        "; {} travel moves kept only as G; dropped (geometry only): {} retractions, \
         {} extrude-only moves (unretract/prime), {} zero-length moves, \
         {} purge moves (start-code extrusion before Z is set, at z <= 0, \
         or descending before the first layer), {} other commands",
        r.travel_moves,
        r.retractions,
        r.extrude_only_moves,
        r.zero_length_moves,
        r.purge_moves,
        r.other_commands
    );
    if r.tool_changes > 0 {
        s += &format!(
            "; {} tool changes ignored (the format has one tool)",
            r.tool_changes
        );
    }
    if r.hints_used + r.hints_ignored > 0 {
        s += &format!(
            "; node-number comments: {} used, {} ignored",
            r.hints_used, r.hints_ignored
        );
    }
    s
}

/// Converts into two temporary files beside their destinations; both are
/// renamed into place only when the whole conversion succeeded.
fn convert(a: &Args, input: &[u8], opts: &ConvertOptions) -> CliResult<ConvertReport> {
    let mut p = AtomicOutput::create(&a.output.join("paths.txt"), a.force)?;
    let mut c = AtomicOutput::create(&a.output.join("corners.txt"), a.force)?;
    let report = gcode_to_paths_streaming(input, opts, &mut p, &mut c).map_err(|e| match e {
        ConvertError::Io(m) => CliError::other(format!("{}: {m}", a.output.display())),
        e => CliError::input(format!("{}: {e}", show(&a.input))),
    })?;
    p.commit()?;
    c.commit()?;
    Ok(report)
}

pub fn run(a: Args) -> CliResult {
    if a.output == Path::new("-") {
        return Err(CliError::input(
            "to-paths writes two files (paths.txt and corners.txt): -o needs a directory",
        ));
    }
    if !(a.arc_tolerance > 0.0 && a.arc_tolerance.is_finite()) {
        return Err(CliError::input(
            "--arc-tolerance must be a positive number of mm",
        ));
    }
    if let Some(s) = a.flatten_step {
        if !(s > 0.0 && s.is_finite()) {
            return Err(CliError::input(
                "--flatten-step must be a positive number of mm",
            ));
        }
    }
    let input = read_input(&a.input)?;
    let opts = ConvertOptions {
        flatten: a.flatten,
        flatten_step: a.flatten_step,
        linearize_arcs: a.linearize_arcs,
        arc_tolerance: a.arc_tolerance,
        node_comments: !a.ignore_node_comments,
    };
    if a.output.exists() && !a.output.is_dir() {
        return Err(CliError::other(format!(
            "{} exists and is not a directory",
            a.output.display()
        )));
    }
    let created = !a.output.exists();
    fs::create_dir_all(&a.output)
        .map_err(|e| CliError::other(format!("cannot create {}: {e}", a.output.display())))?;
    let result = convert(&a, &input, &opts);
    if result.is_err() && created {
        // Leave nothing behind: the directory is empty (the files were
        // temporary and are gone).
        let _ = fs::remove_dir(&a.output);
    }
    let report = result?;
    if !a.quiet {
        eprintln!(
            "gcz to-paths: {} -> {}/{{paths,corners}}.txt: {}",
            show(&a.input),
            a.output.display(),
            summary(&report)
        );
    }
    Ok(())
}
