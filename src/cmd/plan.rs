//! `gcz plan`: plan continuous Voronoi toolpaths for a solid and write
//! paths.txt, corners.txt, plan.gcode and metrics.json (see
//! crates/planner/README.md).

use crate::util::{write_output, CliError, CliResult};
use gcz_planner::report::{run_case, table, thesis_cases, RunOptions, RunReport};
use gcz_planner::{place, CellSpec, Mesh, Solid};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Ranges of the options (stated in `--help`; a value outside is refused
/// with exit code 2, naming the option, the value and the range).
const CUBE_EDGE_MM: (f64, f64) = (1.0, 1000.0);
const SPHERE_RADIUS_MM: (f64, f64) = (0.5, 500.0);
const LAYER_HEIGHT_MM: (f64, f64) = (0.01, 10.0);
const BASE_LAYERS: (i64, i64) = (0, 100);
const SHELLS: (i64, i64) = (0, 50);
const SKIN_LAYERS: (i64, i64) = (0, 100);
const SKIN_ANGLE: (f64, f64) = (-360.0, 360.0);
const SHELL_SPACING_MM: (f64, f64) = (0.1, 10.0);
const REPEAT: (i64, i64) = (1, 100);
const THREADS: (i64, i64) = (1, 64);

#[derive(clap::Args)]
pub struct Args {
    /// Built-in solid: cube (default), sphere or holed-block (65 x 40 x 35
    /// mm, 20 mm hole). Not with --stl.
    #[arg(long, conflicts_with = "stl")]
    solid: Option<String>,
    /// Cube edge, 1 to 1000 mm (default 30), or sphere radius, 0.5 to 500
    /// mm (default 20). Not with holed-block (fixed size) or --stl.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "stl")]
    size: Option<f64>,
    /// Plan an STL mesh instead of a built-in solid (moved to the origin).
    #[arg(long, value_name = "FILE")]
    stl: Option<PathBuf>,
    /// Join open pieces of a mesh's outline (missing triangles, cracks)
    /// across gaps up to this many mm, 0 to 5 (0: none), before the
    /// pieces that still do not close are left out with a warning.
    #[arg(long, value_name = "MM", default_value_t = gcz_planner::closing::DEFAULT_CLOSING_RADIUS_MM, allow_negative_numbers = true)]
    closing_radius: f64,
    /// Cells: random:N (3D sites), grid:AxB (vertical prisms, A columns
    /// along X by B rows along Y), grid:N (about N prisms in the part's X:Y
    /// aspect, as the thesis counts: grid:104 on the holed block is 13x8),
    /// composite:P,Q (P in the left half of the box, Q in the right).
    #[arg(long, default_value = "random:100")]
    cells: String,
    /// Seed of the random sites.
    #[arg(long, default_value_t = 7, allow_negative_numbers = true)]
    seed: u64,
    /// Layer height, 0.01 to 10 mm (and at most 20000 layers).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    layer_height: f64,
    /// Traversal algorithm (naive, improved-naive, yaman, hierholzer,
    /// modified-hierholzer, converter, proposed).
    #[arg(long, default_value = "proposed")]
    algorithm: String,
    /// Output directory (created if missing).
    #[arg(short, long, value_name = "OUTDIR")]
    output: Option<PathBuf>,
    /// Overwrite existing output files (without it, existing files are
    /// refused before planning).
    #[arg(short, long)]
    force: bool,
    /// Run every algorithm on this case and print the table.
    #[arg(long)]
    compare: bool,
    /// Run the thesis's 16 cases (12 without --bunny) with every algorithm
    /// and print the tables.
    #[arg(long)]
    bench: bool,
    /// STL of the Stanford bunny for --bench: its four cases run only when
    /// it is given (e.g. ../shared/corpus/stl/stanford_bunny_JerryAZR.stl).
    #[arg(long, value_name = "FILE", requires = "bench")]
    bunny: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Solid base (thesis 4.7.2): print the first N layers, 0 to 100, with
    /// --base-cells (a base taller than the part makes all of it base).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    base_layers: i64,
    /// Cells of the base layers (default: a grid of about 1 mm squares).
    #[arg(long)]
    base_cells: Option<String>,
    /// Perimeter shells (thesis 4.7.3): closed loops inside the outline,
    /// 0 to 50 (2, as PrusaSlicer's and Cura's 2 perimeters; the outline
    /// itself is printed too).
    #[arg(long, default_value_t = 2, allow_negative_numbers = true)]
    shells: i64,
    /// Distance between shells (and from the outline to the first), 0.1 to
    /// 10 mm (default: the line width, 0.45 mm unless --config sets it; the
    /// thesis used 0.5).
    #[arg(long, allow_negative_numbers = true)]
    shell_spacing: Option<f64>,
    /// Solid top layers, 0 to 100: a layer within this many layers under a
    /// surface facing up is filled with lines inside its shells.
    #[arg(long, default_value_t = 3, allow_negative_numbers = true)]
    top: i64,
    /// Solid bottom layers, 0 to 100: the first layers of the part and
    /// those over an overhang.
    #[arg(long, default_value_t = 3, allow_negative_numbers = true)]
    bottom: i64,
    /// Direction of the solid lines on even layers, degrees from X, -360 to
    /// 360; odd layers turn 90 degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    skin_angle: f64,
    /// The thesis's bare lattice: the outline and the cell walls only
    /// (--shells 0 --top 0 --bottom 0), as its figures and tables are.
    #[arg(long, conflicts_with_all = ["shells", "top", "bottom", "shell_spacing", "skin_angle"])]
    lattice: bool,
    /// Do not generate G-code (no plan.gcode, no G-code size column).
    #[arg(long)]
    no_gcode: bool,
    /// Time each traversal this many times, 1 to 100, and report the
    /// fastest (default: 3 with --bench, 1 otherwise).
    #[arg(long, allow_negative_numbers = true)]
    repeat: Option<i64>,
    /// Worker threads for --bench (cases run in parallel), 1 to 64.
    #[arg(long, default_value_t = 2, allow_negative_numbers = true)]
    threads: i64,
    /// Fraction of the target line volume each pass deposits (every edge is
    /// printed twice), more than 0 and at most 2.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    flow: f64,
    /// Printer settings for plan.gcode: the TOML file of `gcz from-paths
    /// --config` (its bed and max_z too; --flow multiplies its
    /// extrusion_multiplier; its prime_line is for from-paths: gcz plan
    /// primes unless --no-prime).
    #[arg(long, value_name = "FILE", conflicts_with = "bench")]
    config: Option<PathBuf>,
    /// Bed size WxH in mm, X by Y, 50 to 10000 each (default 220x220, or
    /// `bed` of --config). The part is centred on it unless --offset.
    #[arg(long, value_name = "WxH", conflicts_with = "bench")]
    bed: Option<String>,
    /// Put the part's min X/Y corner at X,Y mm on the bed instead of
    /// centring it.
    #[arg(
        long,
        value_name = "X,Y",
        allow_hyphen_values = true,
        conflicts_with = "bench"
    )]
    offset: Option<String>,
    /// The printer's Z height, 1 to 10000 mm (default 250, or `max_z` of
    /// --config): a taller part is refused.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "bench")]
    max_z: Option<f64>,
    /// Leave out the prime line (a purge along the bed's front edge before
    /// the first layer).
    #[arg(long, conflicts_with = "bench")]
    no_prime: bool,
    /// Leave out the skirt (one loop around the first layer's convex hull,
    /// printed first on that layer).
    #[arg(long, conflicts_with = "bench")]
    no_skirt: bool,
    /// Distance of the skirt from the first layer, 0.5 to 50 mm.
    #[arg(long, default_value_t = gcz_planner::place::SKIRT_DISTANCE_MM, allow_negative_numbers = true, conflicts_with_all = ["bench", "no_skirt"])]
    skirt_distance: f64,
}

/// Refuses `value` of option `name` outside `[lo, hi]` (exit code 2).
fn check_range<T: PartialOrd + std::fmt::Display>(
    name: &str,
    value: T,
    (lo, hi): (T, T),
    unit: &str,
) -> CliResult<T> {
    // (written so that NaN is refused too)
    if value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(CliError::input(format!(
            "{name} {value} is out of range: it must be {lo} to {hi}{unit}"
        )))
    }
}

/// A planner error: the inputs' (exit code 2) or the planner's own (1).
fn plan_error(e: gcz_planner::PlanError) -> CliError {
    if e.is_input() {
        CliError::input(e.to_string())
    } else {
        CliError::other(e.to_string())
    }
}

/// The files `gcz plan -o DIR` writes.
fn output_files(dir: &Path, gcode: bool) -> Vec<PathBuf> {
    let mut v = vec![dir.join("paths.txt"), dir.join("corners.txt")];
    if gcode {
        v.push(dir.join("plan.gcode"));
        v.push(dir.join("plan.gcode.gcz"));
    }
    v.push(dir.join("metrics.json"));
    v
}

/// Refuses, before any planning, an output directory that is a file or
/// that already holds an output file (without `-f`).
fn check_output(dir: &Path, force: bool, gcode: bool) -> CliResult {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!(
            "-o {} is not a directory",
            dir.display()
        )));
    }
    if !force {
        if let Some(f) = output_files(dir, gcode).iter().find(|f| f.exists()) {
            return Err(CliError::other(format!(
                "{} already exists; use -f to overwrite it",
                f.display()
            )));
        }
    }
    Ok(())
}

fn load_solid(a: &Args) -> CliResult<Solid> {
    if let Some(p) = &a.stl {
        return load_stl(p, a.closing_radius);
    }
    let name = a.solid.as_deref().unwrap_or("cube");
    let size = |(lo, hi): (f64, f64), what: &str, default: f64| -> CliResult<f64> {
        match a.size {
            Some(s) if !(s >= lo && s <= hi) => Err(CliError::input(format!(
                "--size {s} is out of range: the {name}'s {what} must be {lo} to {hi} mm"
            ))),
            Some(s) => Ok(s),
            None => Ok(default),
        }
    };
    match name {
        "cube" => Ok(Solid::cube(size(CUBE_EDGE_MM, "edge", 30.0)?)),
        "sphere" => Ok(Solid::sphere(size(SPHERE_RADIUS_MM, "radius", 20.0)?)),
        "holed-block" => match a.size {
            Some(s) => Err(CliError::input(format!(
                "--size {s} does not apply to holed-block (its size is fixed: 65 x 40 x 35 mm)"
            ))),
            None => Ok(Solid::holed_block()),
        },
        other => Err(CliError::input(format!(
            "unknown solid {other:?} (cube, sphere, holed-block, or --stl FILE)"
        ))),
    }
}

fn load_stl(p: &Path, closing_radius: f64) -> CliResult<Solid> {
    let bytes = std::fs::read(p)
        .map_err(|e| CliError::input(format!("cannot read {}: {e}", p.display())))?;
    let mut m = Mesh::from_stl_bytes(&bytes)
        .map_err(|e| CliError::input(format!("{}: {e}", p.display())))?;
    m.to_origin();
    m.closing_radius = closing_radius;
    Ok(Solid::Mesh(m))
}

/// Parses `A<sep>B` of option `name` into two numbers.
fn pair(name: &str, text: &str, sep: char, form: &str) -> CliResult<[f64; 2]> {
    let bad = || CliError::input(format!("{name} {text:?} is not {form}"));
    let (a, b) = text.split_once(sep).ok_or_else(bad)?;
    let num = |t: &str| t.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    match (num(a), num(b)) {
        (Some(a), Some(b)) => Ok([a, b]),
        _ => Err(bad()),
    }
}

/// The printer settings of plan.gcode: defaults, then --config, then the
/// flags. Each edge is printed twice, so by default each pass deposits
/// half the target volume (`flow` = 0.5 on the extrusion multiplier).
fn printer(a: &Args) -> CliResult<gcz_paths::PrintSettings> {
    let mut s = match &a.config {
        Some(p) => {
            let t = std::fs::read_to_string(p)
                .map_err(|e| CliError::input(format!("cannot read {}: {e}", p.display())))?;
            gcz_paths::PrintSettings::from_toml(&t)
                .map_err(|e| CliError::input(format!("{}: {e}", p.display())))?
        }
        None => gcz_paths::PrintSettings::default(),
    };
    s.extrusion_multiplier *= a.flow;
    if let Some(b) = &a.bed {
        let [w, h] = pair("--bed", b, 'x', "WxH in mm (e.g. 220x220)")?;
        let (lo, hi) = gcz_paths::BED_MM;
        for v in [w, h] {
            check_range("--bed", v, (lo, hi), " mm on each side")?;
        }
        s.bed = [w, h];
    }
    if let Some(z) = a.max_z {
        check_range("--max-z", z, gcz_paths::MAX_Z_MM, " mm")?;
        s.max_z = z;
    }
    s.prime_line = !a.no_prime;
    s.validate().map_err(|e| CliError::input(e.to_string()))?;
    Ok(s)
}

type Case = (String, Solid, CellSpec);

/// Runs the cases on `threads` workers; results in case order.
fn run_parallel(
    cases: &[Case],
    threads: usize,
    layer_height: f64,
    algs: &[&str],
    gfn: Option<gcz_planner::report::GcodeFn<'_>>,
    repeats: usize,
) -> CliResult<Vec<Vec<RunReport>>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    type Slot = Option<Result<Vec<RunReport>, CliError>>;
    let out: Mutex<Vec<Slot>> = Mutex::new((0..cases.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some((name, solid, cells)) = cases.get(i) else {
                    break;
                };
                let opts = RunOptions {
                    layer_height,
                    gcode: gfn,
                    keep_plans: false,
                    repeats,
                    geom: Default::default(),
                };
                let r = run_case(name, solid, cells, algs, &opts)
                    .map(|(reports, _)| reports)
                    .map_err(|e| {
                        let e = plan_error(e);
                        CliError {
                            message: format!("{name}: {}", e.message),
                            code: e.code,
                        }
                    });
                if let Ok(mut o) = out.lock() {
                    o[i] = Some(r);
                }
            });
        }
    });
    let out = out
        .into_inner()
        .map_err(|_| CliError::other("a benchmark worker panicked"))?;
    out.into_iter()
        .map(|r| match r {
            Some(Ok(v)) => Ok(v),
            Some(Err(e)) => Err(e),
            None => Err(CliError::other("a benchmark case did not run")),
        })
        .collect()
}

/// The warning about outline pieces left out and the note about gaps
/// closed, on stderr.
fn outline_notes(r: &RunReport, closing_radius: f64) {
    if let Some(c) = r.closed_gaps {
        let mut said = Vec::new();
        if c.gaps > 0 {
            said.push(format!(
                "{} gaps in the outline were closed by straight edges, the widest {:.3} mm",
                c.gaps, c.widest
            ));
        }
        if c.slivers > 0 {
            said.push(format!(
                "{} pieces of outline no longer than the closing radius were left out",
                c.slivers
            ));
        }
        eprintln!(
            "gcz plan: note: the mesh is not a closed surface: on {} layers (the first at z={:.3}), {} (--closing-radius {closing_radius} mm)",
            c.layers,
            c.first_z,
            said.join(", and ")
        );
    }
    if let Some(o) = r.open_outline {
        let p = o.first_piece;
        let hint = if o.widest_gap <= gcz_planner::closing::CLOSING_RADIUS_RANGE_MM.1 {
            format!(
                "; --closing-radius {:.3} would join every piece",
                (o.widest_gap * 1000.0).ceil() / 1000.0
            )
        } else {
            String::new()
        };
        eprintln!(
            "gcz plan: warning: the mesh is not a closed surface: {} layers had outline pieces that do not close across gaps up to --closing-radius {closing_radius} mm, and those pieces were left out; the first is layer {} (z={:.3}), a piece from ({:.3}, {:.3}) to ({:.3}, {:.3}) mm (the mesh's coordinates moved to the origin) whose nearest start is {:.3} mm away{hint}",
            o.layers, o.first_layer, o.first_z, p.start[0], p.start[1], p.end[0], p.end[1], p.gap
        );
    }
}

fn print_reports(reports: &[RunReport], json: bool) -> CliResult {
    if json {
        let s = serde_json::to_string_pretty(reports)
            .map_err(|e| CliError::other(format!("cannot format JSON: {e}")))?;
        println!("{s}");
    } else {
        print!("{}", table(reports));
    }
    Ok(())
}

pub fn run(a: Args) -> CliResult {
    check_range("--layer-height", a.layer_height, LAYER_HEIGHT_MM, " mm")?;
    if !(a.flow.is_finite() && a.flow > 0.0 && a.flow <= 2.0) {
        return Err(CliError::input(format!(
            "--flow {} is out of range: it must be more than 0 and at most 2",
            a.flow
        )));
    }
    let base_layers = check_range("--base-layers", a.base_layers, BASE_LAYERS, "")? as usize;
    let (shells, top, bottom) = if a.lattice {
        (0, 0, 0)
    } else {
        (
            check_range("--shells", a.shells, SHELLS, "")? as usize,
            check_range("--top", a.top, SKIN_LAYERS, "")? as usize,
            check_range("--bottom", a.bottom, SKIN_LAYERS, "")? as usize,
        )
    };
    let skin_angle = check_range("--skin-angle", a.skin_angle, SKIN_ANGLE, " degrees")?;
    if let Some(sp) = a.shell_spacing {
        check_range("--shell-spacing", sp, SHELL_SPACING_MM, " mm")?;
    }
    let repeat = match a.repeat {
        Some(r) => Some(check_range("--repeat", r, REPEAT, "")? as usize),
        None => None,
    };
    let threads = check_range("--threads", a.threads, THREADS, "")? as usize;
    check_range(
        "--closing-radius",
        a.closing_radius,
        gcz_planner::closing::CLOSING_RADIUS_RANGE_MM,
        " mm",
    )?;
    let has_gcode = !a.no_gcode;
    let algs = gcz_planner::plan::algorithms();
    if a.bench {
        // the thesis's cases as the thesis prints them: at the solids' own
        // coordinates, no prime line, default printer
        let bench_settings = gcz_paths::PrintSettings {
            extrusion_multiplier: a.flow,
            ..Default::default()
        };
        let gcode = |pf: &gcz_paths::PathFile, _: &gcz_planner::plan::Plan| {
            place::write_gcode(pf, &bench_settings, [0.0; 2], None, None)
        };
        let gfn: Option<gcz_planner::report::GcodeFn<'_>> =
            if has_gcode { Some(&gcode) } else { None };
        let bunny = match &a.bunny {
            Some(p) => Some(load_stl(p, a.closing_radius)?),
            None => {
                eprintln!(
                    "gcz plan --bench: no --bunny FILE given: the 4 bunny cases are skipped (12 of the thesis's 16 cases run)"
                );
                None
            }
        };
        let t0 = Instant::now();
        let cases = thesis_cases(bunny.as_ref(), a.seed);
        let repeats = repeat.unwrap_or(3);
        let results = run_parallel(&cases, threads, a.layer_height, &algs, gfn, repeats)?;
        let wall = t0.elapsed().as_secs_f64();
        let mut all = Vec::new();
        let mut ratios = Vec::new();
        for reports in results {
            if !a.json {
                println!("{}", table(&reports));
            }
            let t = |alg: &str| {
                reports
                    .iter()
                    .find(|r| r.algorithm == alg)
                    .map(|r| r.plan_s)
            };
            if let (Some(p), Some(m), Some(r)) =
                (t("proposed"), t("modified-hierholzer"), reports.first())
            {
                ratios.push((r.case.clone(), p, m));
            }
            all.extend(reports);
        }
        if !a.json && !ratios.is_empty() {
            print!("{}", gcz_planner::report::ratio_summary(&ratios, repeats));
        }
        if a.json {
            print_reports(&all, true)?;
        } else {
            let geo: f64 = all
                .iter()
                .filter(|r| r.algorithm == algs[0])
                .map(|r| r.geometry_s)
                .sum();
            let plan: f64 = all.iter().map(|r| r.plan_s).sum();
            println!(
                "{} cases x {} algorithms: wall {wall:.2} s on {} threads (geometry {geo:.2} s, traversal {plan:.2} s, the rest is G-code and file writing)",
                all.len() / algs.len().max(1),
                algs.len(),
                threads
            );
        }
        return Ok(());
    }
    if a.compare && a.output.is_some() {
        return Err(CliError::input("-o writes one plan; drop --compare or -o"));
    }
    if let Some(dir) = &a.output {
        check_output(dir, a.force, has_gcode)?;
    }
    let settings = printer(&a)?;
    let shell_spacing = a.shell_spacing.unwrap_or(settings.line_width);
    let skirt = if a.no_skirt {
        None
    } else {
        Some(check_range(
            "--skirt-distance",
            a.skirt_distance,
            place::SKIRT_RANGE_MM,
            " mm",
        )?)
    };
    let offset = match &a.offset {
        Some(o) => Some(pair("--offset", o, ',', "X,Y in mm (e.g. 10,20)")?),
        None => None,
    };
    let solid = load_solid(&a)?;
    let bb = solid.bbox();
    // placement is the G-code's: without G-code nothing is printed, and
    // paths.txt / corners.txt keep the solid's coordinates either way
    let placement = if has_gcode {
        let p = place::place(&bb, &settings, offset).map_err(plan_error)?;
        if settings.prime_line {
            place::check_prime_line(&p, &settings).map_err(plan_error)?;
        }
        if let Some(d) = skirt {
            place::check_skirt(&p, &settings, d, settings.prime_line).map_err(plan_error)?;
        }
        Some(p)
    } else {
        None
    };
    let shift = placement.map_or([0.0; 2], |p| p.shift);
    // the walk prints every edge twice at --flow each; the skins once, at
    // the full volume of the settings
    let skin_multiplier = settings.extrusion_multiplier / a.flow;
    let gcode = |pf: &gcz_paths::PathFile, plan: &gcz_planner::plan::Plan| {
        let solid = place::solid_lines(plan, skin_multiplier);
        place::write_gcode(pf, &settings, shift, skirt, solid.as_ref())
    };
    let gfn: Option<gcz_planner::report::GcodeFn<'_>> = if has_gcode { Some(&gcode) } else { None };
    let xy = [bb.max[0] - bb.min[0], bb.max[1] - bb.min[1]];
    let cells =
        CellSpec::parse(&a.cells, a.seed, xy).map_err(|e| CliError::input(e.to_string()))?;
    let case = format!(
        "{} {}",
        a.stl
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| solid.name().to_string()),
        cells.describe()
    );
    let chosen: Vec<&str> = if a.compare {
        algs.clone()
    } else {
        if !algs.contains(&a.algorithm.as_str()) {
            return Err(CliError::input(format!(
                "unknown algorithm {:?} (known: {})",
                a.algorithm,
                algs.join(", ")
            )));
        }
        vec![a.algorithm.as_str()]
    };
    let base_spec = if base_layers > 0 {
        Some(match &a.base_cells {
            Some(s) => {
                CellSpec::parse(s, a.seed, xy).map_err(|e| CliError::input(e.to_string()))?
            }
            None => {
                // about 1 mm squares; a part over 500 x 500 mm gets larger
                // ones, at most the grid limit
                let n = |k: usize| (xy[k].ceil() as usize).clamp(1, 1000);
                let (mut nx, mut ny) = (n(0), n(1));
                if nx * ny > gcz_planner::cells::MAX_GRID_CELLS {
                    (nx, ny) = gcz_planner::cells::grid_about(
                        gcz_planner::cells::MAX_GRID_CELLS,
                        xy[0] / xy[1],
                    );
                }
                CellSpec::Grid { nx, ny }
            }
        })
    } else {
        None
    };
    let opts = RunOptions {
        geom: gcz_planner::plan::GeomOptions {
            base: base_spec.as_ref().map(|s| (base_layers, s)),
            shells,
            shell_spacing,
            skin: Some(gcz_planner::skin::SkinOptions {
                top,
                bottom,
                line_width: settings.line_width,
                angle: skin_angle,
            }),
        },
        layer_height: a.layer_height,
        gcode: gfn,
        keep_plans: a.output.is_some(),
        repeats: repeat.unwrap_or(1),
    };
    let (reports, plans) = run_case(&case, &solid, &cells, &chosen, &opts).map_err(plan_error)?;
    if let Some(r) = reports.first() {
        outline_notes(r, a.closing_radius);
    }
    if let Some(dir) = &a.output {
        std::fs::create_dir_all(dir)
            .map_err(|e| CliError::other(format!("cannot create {}: {e}", dir.display())))?;
        let (plan, pf) = &plans[0];
        let (_, p, c) =
            gcz_planner::plan::file_sizes(pf).map_err(|e| CliError::other(e.to_string()))?;
        write_output(&dir.join("paths.txt"), a.force, &p)?;
        write_output(&dir.join("corners.txt"), a.force, &c)?;
        if has_gcode {
            let g = gcode(pf, plan).map_err(CliError::other)?;
            write_output(&dir.join("plan.gcode"), a.force, &g)?;
            let z = gcz_codec::encode(&g, &gcz_codec::EncodeOptions::default())
                .map_err(|e| CliError::other(format!("encoding plan.gcode: {e}")))?;
            write_output(&dir.join("plan.gcode.gcz"), a.force, &z)?;
        }
        let per_layer: Vec<_> = plan
            .layers
            .iter()
            .map(|l| {
                let skin = match (l.skin.is_empty(), l.skin_full) {
                    (true, _) => "none",
                    (false, true) => "full",
                    (false, false) => "part",
                };
                serde_json::json!({"z": l.z, "skin": skin, "metrics": l.metrics})
            })
            .collect();
        let m = serde_json::json!({
            "report": reports[0],
            "cells": {"spec": cells.describe(), "count": cells.count()},
            "layer_height": a.layer_height,
            "seed": a.seed,
            "placement": placement.map(|p| serde_json::json!({
                "bed": settings.bed,
                "max_z": settings.max_z,
                "shift": p.shift,
                "min": p.min,
                "max": p.max,
                "prime_line": settings.prime_line,
                "skirt_mm": skirt,
            })),
            "shells": {"count": shells, "spacing_mm": shell_spacing},
            "skin": {
                "top": top,
                "bottom": bottom,
                "angle": skin_angle,
                "layers": plan.layers.iter().filter(|l| !l.skin.is_empty()).count(),
                "line_mm": plan.layers.iter().flat_map(|l| &l.skin).map(|l| {
                    l.windows(2).map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1])).sum::<f64>()
                }).sum::<f64>(),
            },
            "layers": per_layer,
        });
        let s = serde_json::to_vec_pretty(&m)
            .map_err(|e| CliError::other(format!("cannot format JSON: {e}")))?;
        write_output(&dir.join("metrics.json"), a.force, &s)?;
    }
    print_reports(&reports, a.json)
}
