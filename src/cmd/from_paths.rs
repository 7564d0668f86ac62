//! `gcz from-paths DIR -o OUT`: DIR/paths.txt + DIR/corners.txt -> G-code.

use std::fs;
use std::path::{Path, PathBuf};

use gcz_paths::{GcodeWriter, PathFile, PrintSettings, WriteError};

use crate::util::{show, AtomicOutput, CliError, CliResult};

#[derive(clap::Args)]
#[command(after_help = "\
Settings come from the defaults (a generic Marlin printer, 0.4 mm nozzle,
1.75 mm filament), then --config FILE (TOML, any subset of the keys that
--print-config lists), then the flags.

Examples:
  gcz from-paths part/ -o part.gcode
  gcz from-paths part/ -o - --relative-e --z-hop 0.4 | less
  gcz from-paths --print-config > printer.toml    # edit, then:
  gcz from-paths part/ -o part.gcode --config printer.toml --nozzle-temp 215

Exit code 2 for bad paths/corners files or settings; nothing is written then.")]
pub struct Args {
    /// Directory holding paths.txt and corners.txt.
    #[arg(required_unless_present = "print_config")]
    pub dir: Option<PathBuf>,
    /// Output G-code file (`-` for standard output).
    #[arg(short, long, required_unless_present = "print_config")]
    pub output: Option<PathBuf>,
    /// Overwrite an existing output file.
    #[arg(short, long)]
    pub force: bool,
    /// Print nothing on success.
    #[arg(short, long)]
    pub quiet: bool,
    /// Print settings from a TOML file.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Print the settings in effect (defaults + --config + flags) as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Filament diameter, mm [1.75].
    #[arg(long, value_name = "MM")]
    pub filament_diameter: Option<f64>,
    /// Extrusion line width, mm [0.45].
    #[arg(long, value_name = "MM")]
    pub line_width: Option<f64>,
    /// Flow factor on all extrusion [1.0; 0.5 for a doubled plan, whose
    /// every edge is printed twice, as gcz plan's paths.txt].
    #[arg(long, value_name = "F")]
    pub extrusion_multiplier: Option<f64>,
    /// Print speed, mm/s [40].
    #[arg(long, value_name = "MM_S")]
    pub print_speed: Option<f64>,
    /// First-layer print speed, mm/s [20].
    #[arg(long, value_name = "MM_S")]
    pub first_layer_speed: Option<f64>,
    /// Travel speed, mm/s [150].
    #[arg(long, value_name = "MM_S")]
    pub travel_speed: Option<f64>,
    /// Z move speed, mm/s [10].
    #[arg(long, value_name = "MM_S")]
    pub z_speed: Option<f64>,
    /// Retraction length on travel, mm (0 = none) [0.8].
    #[arg(long, value_name = "MM")]
    pub retract_length: Option<f64>,
    /// Retraction speed, mm/s [35].
    #[arg(long, value_name = "MM_S")]
    pub retract_speed: Option<f64>,
    /// Shortest travel that retracts, mm [1].
    #[arg(long, value_name = "MM")]
    pub retract_min_travel: Option<f64>,
    /// Z lift during retracted travels, mm [0].
    #[arg(long, value_name = "MM")]
    pub z_hop: Option<f64>,
    /// Relative E (M83).
    #[arg(long, conflicts_with = "absolute_e")]
    pub relative_e: bool,
    /// Absolute E (M82) [default].
    #[arg(long)]
    pub absolute_e: bool,
    /// Nozzle temperature, C [210].
    #[arg(long, value_name = "C")]
    pub nozzle_temp: Option<f64>,
    /// Bed temperature, C (0 = no bed heating) [60].
    #[arg(long, value_name = "C")]
    pub bed_temp: Option<f64>,
    /// Fan speed 0..255 [255].
    #[arg(long, value_name = "S")]
    pub fan_speed: Option<u8>,
    /// First layer (0-based) with the fan on [1].
    #[arg(long, value_name = "N")]
    pub fan_layer: Option<usize>,
    /// Print a purge line before the part (to-paths reads it back as extrusion).
    #[arg(long)]
    pub prime_line: bool,
    /// Do not write `;GCZ_NODES:` comments (then to-paths renumbers the nodes).
    #[arg(long)]
    pub no_node_comments: bool,
    /// File whose text replaces the generated start G-code ({nozzle_temp}, {bed_temp} are filled in).
    #[arg(long, value_name = "FILE")]
    pub start_gcode: Option<PathBuf>,
    /// File whose text replaces the generated end G-code.
    #[arg(long, value_name = "FILE")]
    pub end_gcode: Option<PathBuf>,
}

fn read_text(p: &Path, what: &str) -> CliResult<String> {
    let b = fs::read(p)
        .map_err(|e| CliError::other(format!("cannot read {what} {}: {e}", p.display())))?;
    String::from_utf8(b)
        .map_err(|_| CliError::input(format!("{what} {} is not UTF-8 text", p.display())))
}

/// The settings, and whether the extrusion multiplier was given (by the
/// flag or the config file).
fn settings(a: &Args) -> CliResult<(PrintSettings, bool)> {
    let mut multiplier_given = a.extrusion_multiplier.is_some();
    let mut s = match &a.config {
        Some(p) => {
            let text = read_text(p, "config file")?;
            multiplier_given |= PrintSettings::toml_sets(&text, "extrusion_multiplier");
            PrintSettings::from_toml(&text)
                .map_err(|e| CliError::input(format!("{}: {e}", p.display())))?
        }
        None => PrintSettings::default(),
    };
    macro_rules! set {
        ($($f:ident),*) => { $( if let Some(v) = a.$f { s.$f = v; } )* };
    }
    set!(
        filament_diameter,
        line_width,
        extrusion_multiplier,
        print_speed,
        first_layer_speed,
        travel_speed,
        z_speed,
        retract_length,
        retract_speed,
        retract_min_travel,
        z_hop,
        nozzle_temp,
        bed_temp,
        fan_speed,
        fan_layer
    );
    if a.relative_e {
        s.relative_e = true;
    }
    if a.absolute_e {
        s.relative_e = false;
    }
    if a.prime_line {
        s.prime_line = true;
    }
    if a.no_node_comments {
        s.node_comments = false;
    }
    if let Some(p) = &a.start_gcode {
        s.start_gcode = Some(read_text(p, "start G-code")?);
    }
    if let Some(p) = &a.end_gcode {
        s.end_gcode = Some(read_text(p, "end G-code")?);
    }
    s.validate().map_err(|e| CliError::input(e.to_string()))?;
    Ok((s, multiplier_given))
}

pub fn run(a: Args) -> CliResult {
    let (mut s, multiplier_given) = settings(&a)?;
    if a.print_config {
        print!("{}", s.to_toml());
        return Ok(());
    }
    let (Some(dir), Some(output)) = (&a.dir, &a.output) else {
        return Err(CliError::input("from-paths needs DIR and -o OUT"));
    };
    if !dir.is_dir() {
        return Err(CliError::input(format!(
            "{} is not a directory (it must hold paths.txt and corners.txt)",
            dir.display()
        )));
    }
    let read = |name: &str| {
        let p = dir.join(name);
        fs::read(&p).map_err(|e| CliError::input(format!("cannot read {}: {e}", p.display())))
    };
    let (paths, corners) = (read("paths.txt")?, read("corners.txt")?);
    let pf = PathFile::read(&paths, &corners)
        .map_err(|e| CliError::input(format!("{}: {e}", dir.display())))?;
    if !multiplier_given && pf.is_doubled() {
        s.extrusion_multiplier *= 0.5;
        if !a.quiet {
            eprintln!(
                "gcz from-paths: {}: every edge is printed twice (a planned path): each pass at half volume (--extrusion-multiplier {}; give --extrusion-multiplier 1 for full volume)",
                dir.display(),
                s.extrusion_multiplier
            );
        }
    }
    let writer = GcodeWriter::new(s).map_err(|e| CliError::input(e.to_string()))?;
    let mut out = AtomicOutput::create(output, a.force)?;
    let st = writer.write_to(&pf, &mut out).map_err(|e| match e {
        WriteError::Io(m) => CliError::other(format!("{}: {m}", show(output))),
        e => CliError::input(format!("{}: {e}", dir.display())),
    })?;
    out.commit()?;
    if !a.quiet {
        eprintln!(
            "gcz from-paths: {} -> {}: {} layers, {} edges ({:.0} mm printed, {:.0} mm of filament), {} travels, {} retractions",
            dir.display(),
            show(output),
            st.layers,
            st.edges,
            st.print_mm,
            st.filament_mm,
            st.travels,
            st.retractions
        );
    }
    Ok(())
}
