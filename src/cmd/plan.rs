//! `gcz plan`: plan continuous Voronoi toolpaths for a solid and write
//! paths.txt, corners.txt, plan.gcode and metrics.json (see
//! crates/planner/README.md).

use crate::util::{write_output, CliError, CliResult};
use gcz_planner::report::{run_case, table, thesis_cases, RunOptions, RunReport};
use gcz_planner::{CellSpec, Mesh, Solid};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Built-in solid: cube, sphere or holed-block (65 x 40 x 35 mm, 20 mm hole).
    #[arg(long, default_value = "cube")]
    solid: String,
    /// Cube edge or sphere radius, mm (defaults: cube 30, sphere 20).
    #[arg(long)]
    size: Option<f64>,
    /// Plan an STL mesh instead of a built-in solid (moved to the origin).
    #[arg(long, value_name = "FILE")]
    stl: Option<PathBuf>,
    /// Cells: random:N (3D sites), grid:AxB (vertical prisms, A columns
    /// along X by B rows along Y), grid:N (about N prisms in the part's X:Y
    /// aspect, as the thesis counts: grid:104 on the holed block is 13x8),
    /// composite:P,Q (P in the left half of the box, Q in the right).
    #[arg(long, default_value = "random:100")]
    cells: String,
    /// Seed of the random sites.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Layer height, mm.
    #[arg(long, default_value_t = 0.1)]
    layer_height: f64,
    /// Traversal algorithm (naive, improved-naive, yaman, hierholzer,
    /// modified-hierholzer, converter, proposed).
    #[arg(long, default_value = "proposed")]
    algorithm: String,
    /// Output directory (created if missing).
    #[arg(short, long, value_name = "OUTDIR")]
    output: Option<PathBuf>,
    /// Overwrite existing output files.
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
    /// Solid base (thesis 4.7.2): print the first N layers with --base-cells.
    #[arg(long, default_value_t = 0)]
    base_layers: usize,
    /// Cells of the base layers (default: a grid of about 1 mm squares).
    #[arg(long)]
    base_cells: Option<String>,
    /// Perimeter shells (thesis 4.7.3): closed loops inside the outline.
    #[arg(long, default_value_t = 0)]
    shells: usize,
    /// Distance between shells (and from the outline to the first), mm.
    #[arg(long, default_value_t = 0.5)]
    shell_spacing: f64,
    /// Do not generate G-code (no plan.gcode, no G-code size column).
    #[arg(long)]
    no_gcode: bool,
    /// Time each traversal this many times and report the fastest
    /// (default: 3 with --bench, 1 otherwise).
    #[arg(long)]
    repeat: Option<usize>,
    /// Worker threads for --bench (cases run in parallel).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Fraction of the target line volume each pass deposits (every edge is
    /// printed twice).
    #[arg(long, default_value_t = 0.5)]
    flow: f64,
}

fn load_solid(a: &Args) -> CliResult<Solid> {
    if let Some(p) = &a.stl {
        return load_stl(p);
    }
    let size = a.size;
    if let Some(s) = size {
        if !(s.is_finite() && s > 0.0 && s <= 10_000.0) {
            return Err(CliError::input(format!(
                "--size {s} must be in (0, 10000] mm"
            )));
        }
    }
    match a.solid.as_str() {
        "cube" => Ok(Solid::cube(size.unwrap_or(30.0))),
        "sphere" => Ok(Solid::sphere(size.unwrap_or(20.0))),
        "holed-block" => Ok(Solid::holed_block()),
        other => Err(CliError::input(format!(
            "unknown solid {other:?} (cube, sphere, holed-block, or --stl FILE)"
        ))),
    }
}

fn load_stl(p: &Path) -> CliResult<Solid> {
    let bytes = std::fs::read(p)
        .map_err(|e| CliError::input(format!("cannot read {}: {e}", p.display())))?;
    let mut m = Mesh::from_stl_bytes(&bytes)
        .map_err(|e| CliError::input(format!("{}: {e}", p.display())))?;
    m.to_origin();
    Ok(Solid::Mesh(m))
}

/// G-code of a plan (gcz-paths' generator, as `gcz from-paths`).
/// Each edge is printed twice, so by default each pass deposits half the
/// target volume (`flow` = 0.5 on the extrusion multiplier).
fn gcode_of(pf: &gcz_paths::PathFile, flow: f64) -> Result<Vec<u8>, String> {
    let settings = gcz_paths::PrintSettings {
        extrusion_multiplier: flow,
        ..Default::default()
    };
    let w = gcz_paths::GcodeWriter::new(settings).map_err(|e| e.to_string())?;
    w.write(pf).map_err(|e| e.to_string())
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
    type Slot = Option<Result<Vec<RunReport>, String>>;
    let out: Mutex<Vec<Slot>> = Mutex::new(vec![None; cases.len()]);
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, 64) {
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
                    .map_err(|e| format!("{name}: {e}"));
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
            Some(Err(e)) => Err(CliError::other(e)),
            None => Err(CliError::other("a benchmark case did not run")),
        })
        .collect()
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
    if !(a.layer_height.is_finite() && a.layer_height >= 0.01 && a.layer_height <= 10.0) {
        return Err(CliError::input(format!(
            "--layer-height {} must be in [0.01, 10] mm",
            a.layer_height
        )));
    }
    if !(a.flow.is_finite() && a.flow > 0.0 && a.flow <= 2.0) {
        return Err(CliError::input(format!(
            "--flow {} must be in (0, 2]",
            a.flow
        )));
    }
    let flow = a.flow;
    let gcode = move |pf: &gcz_paths::PathFile| gcode_of(pf, flow);
    let has_gcode = !a.no_gcode;
    let gfn: Option<gcz_planner::report::GcodeFn<'_>> = if has_gcode { Some(&gcode) } else { None };
    let algs = gcz_planner::plan::algorithms();
    if a.bench {
        let bunny = match &a.bunny {
            Some(p) => Some(load_stl(p)?),
            None => {
                eprintln!(
                    "gcz plan --bench: no --bunny FILE given: the 4 bunny cases are skipped (12 of the thesis's 16 cases run)"
                );
                None
            }
        };
        let t0 = Instant::now();
        let cases = thesis_cases(bunny.as_ref(), a.seed);
        let repeats = a.repeat.unwrap_or(3).clamp(1, 100);
        let results = run_parallel(&cases, a.threads, a.layer_height, &algs, gfn, repeats)?;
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
                a.threads
            );
        }
        return Ok(());
    }
    if a.compare && a.output.is_some() {
        return Err(CliError::input("-o writes one plan; drop --compare or -o"));
    }
    let solid = load_solid(&a)?;
    let bb = solid.bbox();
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
    let base_spec = if a.base_layers > 0 {
        Some(match &a.base_cells {
            Some(s) => {
                CellSpec::parse(s, a.seed, xy).map_err(|e| CliError::input(e.to_string()))?
            }
            None => {
                let b = solid.bbox();
                let n = |k: usize| ((b.max[k] - b.min[k]).ceil() as usize).clamp(1, 1000);
                CellSpec::Grid { nx: n(0), ny: n(1) }
            }
        })
    } else {
        None
    };
    let opts = RunOptions {
        geom: gcz_planner::plan::GeomOptions {
            base: base_spec.as_ref().map(|s| (a.base_layers, s)),
            shells: a.shells,
            shell_spacing: a.shell_spacing,
        },
        layer_height: a.layer_height,
        gcode: gfn,
        keep_plans: a.output.is_some(),
        repeats: a.repeat.unwrap_or(1).clamp(1, 100),
    };
    let (reports, plans) = run_case(&case, &solid, &cells, &chosen, &opts)
        .map_err(|e| CliError::other(e.to_string()))?;
    if let Some(o) = reports.first().and_then(|r| r.open_outline) {
        eprintln!(
            "gcz plan: warning: the mesh is not a closed surface: {} layers had outline pieces that do not close, and those pieces were left out (the first at z={:.3})",
            o.layers, o.first_z
        );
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
            let g = gcode_of(pf, flow).map_err(CliError::other)?;
            write_output(&dir.join("plan.gcode"), a.force, &g)?;
            let z = gcz_codec::encode(&g, &gcz_codec::EncodeOptions::default())
                .map_err(|e| CliError::other(format!("encoding plan.gcode: {e}")))?;
            write_output(&dir.join("plan.gcode.gcz"), a.force, &z)?;
        }
        let per_layer: Vec<_> = plan
            .layers
            .iter()
            .map(|l| serde_json::json!({"z": l.z, "metrics": l.metrics}))
            .collect();
        let m = serde_json::json!({
            "report": reports[0],
            "layer_height": a.layer_height,
            "seed": a.seed,
            "layers": per_layer,
        });
        let s = serde_json::to_vec_pretty(&m)
            .map_err(|e| CliError::other(format!("cannot format JSON: {e}")))?;
        write_output(&dir.join("metrics.json"), a.force, &s)?;
    }
    print_reports(&reports, a.json)
}
