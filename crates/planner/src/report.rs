//! Runs and tables: one case (solid + cells) planned with one or several
//! algorithms, measured in the thesis's columns (Tables 4.4-4.19), and the
//! 16 thesis cases.

use crate::cells::CellSpec;
use crate::plan::{
    build_geometry_outline, file_sizes, node_tables, plan_layers, to_path_file_with, FileSizes,
    GeomOptions, Plan, Totals,
};
use crate::solid::Solid;
use crate::PlanError;
use std::time::Instant;

/// What one algorithm did on one case.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunReport {
    pub case: String,
    pub algorithm: String,
    /// Slicing + cell diagrams + overlay + numbering, seconds (shared by
    /// every algorithm of a case; measured once).
    pub geometry_s: f64,
    /// The traversal itself, all layers, seconds.
    pub plan_s: f64,
    /// Bytes of the G-code, when a G-code writer was given.
    pub gcode_bytes: Option<usize>,
    pub sizes: FileSizes,
    pub totals: Totals,
    /// Layers that lost open pieces of outline (the mesh is not a closed
    /// surface there).
    pub open_outline: Option<crate::plan::OpenOutline>,
    /// Layers whose open pieces were closed across gaps up to the mesh's
    /// closing radius.
    pub closed_gaps: Option<crate::plan::ClosedGaps>,
}

/// A G-code generator for a finished plan, given as its paths model and
/// the plan itself (for its skin lines); returns the G-code bytes.
pub type GcodeFn<'a> = &'a (dyn Fn(&gcz_paths::PathFile, &Plan) -> Result<Vec<u8>, String> + Sync);

/// How [`run_case`] runs.
#[derive(Clone, Copy)]
pub struct RunOptions<'a> {
    pub layer_height: f64,
    /// G-code generator; `None` leaves the G-code size out.
    pub gcode: Option<GcodeFn<'a>>,
    /// Return the plans (not only their reports).
    pub keep_plans: bool,
    /// Time each traversal this many times, keep the fastest.
    pub repeats: usize,
    /// Solid base and shells.
    pub geom: GeomOptions<'a>,
}

/// A plan and its paths.txt/corners.txt model.
pub type PlanOutput = (Plan, gcz_paths::PathFile);

/// Plans `solid`/`cells` with each algorithm and measures it. The geometry
/// is built once; each traversal is timed `repeats` times and the fastest
/// kept. The repeats go round the algorithms (all of them once, then all
/// again), so that every algorithm's fastest run is taken under the same
/// conditions of a shared machine, not in a stretch of its own; the walks
/// are deterministic, so every run gives the same plan and only the first
/// one is measured for sizes. The plans themselves are returned only with
/// `keep_plans` (a 16-case benchmark would otherwise hold gigabytes).
pub fn run_case(
    case: &str,
    solid: &Solid,
    cells: &CellSpec,
    algorithms: &[&str],
    opts: &RunOptions<'_>,
) -> Result<(Vec<RunReport>, Vec<PlanOutput>), PlanError> {
    let RunOptions {
        layer_height,
        gcode,
        keep_plans,
        repeats,
        geom,
    } = *opts;
    let t0 = Instant::now();
    let (geoms, outline) = build_geometry_outline(solid, cells, layer_height, &geom)?;
    let (open_outline, closed_gaps) = (outline.open, outline.closed);
    let geometry_s = t0.elapsed().as_secs_f64();
    let tables = node_tables(&geoms, 3)?;
    let mut reports = Vec::new();
    let mut plans = Vec::new();
    for &alg in algorithms {
        let plan = plan_layers(&geoms, alg)?;
        let pf = to_path_file_with(&plan, &tables)?;
        let (sizes, _, _) = file_sizes(&pf)?;
        let gcode_bytes = match gcode {
            Some(f) => Some(f(&pf, &plan).map_err(PlanError::Invalid)?.len()),
            None => None,
        };
        reports.push(RunReport {
            case: case.to_string(),
            algorithm: alg.to_string(),
            geometry_s,
            plan_s: plan.plan_time.as_secs_f64(),
            gcode_bytes,
            sizes,
            totals: plan.totals,
            open_outline,
            closed_gaps,
        });
        if keep_plans {
            plans.push((plan, pf));
        }
    }
    for _ in 1..repeats.max(1) {
        for (i, &alg) in algorithms.iter().enumerate() {
            let again = plan_layers(&geoms, alg)?;
            let t = again.plan_time;
            if t.as_secs_f64() < reports[i].plan_s {
                reports[i].plan_s = t.as_secs_f64();
                if let Some((p, _)) = plans.get_mut(i) {
                    p.plan_time = t;
                }
            }
        }
    }
    Ok((reports, plans))
}

fn kb(n: usize) -> String {
    format!("{:.0}", n as f64 / 1024.0)
}

/// The thesis-style table of a case.
pub fn table(reports: &[RunReport]) -> String {
    let mut s = String::new();
    if let Some(r) = reports.first() {
        s.push_str(&format!(
            "{}  ({} layers, geometry {:.3} s)\n",
            r.case, r.totals.layers, r.geometry_s
        ));
    }
    s.push_str(&format!(
        "{:<20} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>8} {:>10}\n",
        "algorithm",
        "plan[ms]",
        "gcode KB",
        "corn KB",
        "path KB",
        "c KB25D",
        "p KB25D",
        "travels",
        "min",
        "U-turns",
        "length mm"
    ));
    for r in reports {
        s.push_str(&format!(
            "{:<20} {:>9.2} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>8} {:>10.0}\n",
            r.algorithm,
            r.plan_s * 1e3,
            r.gcode_bytes.map(kb).unwrap_or_else(|| "-".into()),
            kb(r.sizes.corners_no_25d),
            kb(r.sizes.paths_no_25d),
            kb(r.sizes.corners),
            kb(r.sizes.paths),
            r.totals.fast_travels,
            r.totals.min_fast_travels,
            r.totals.u_turns,
            r.totals.length
        ));
    }
    s
}

/// The seed thesis's planning times, seconds, of modified Hierholzer and
/// of proposed on each of its 16 cases, by the names of [`thesis_cases`]:
/// (name, table, modified Hierholzer, proposed), from the rows "Modified
/// Hierholzer's" and "Proposed (w/o 2.5D Enc.)" of Tables 4.4-4.19 (read
/// by hand from the text; the tables are the source, because the prose
/// beside three of them says "less time" where they give more: 4.12, 4.16
/// and 4.17).
pub const THESIS_TIMES: [(&str, &str, f64, f64); 16] = [
    ("cube random:100", "4.4", 21.651, 19.688),
    ("cube random:400", "4.5", 63.777, 57.238),
    ("cube grid:8x8 (64)", "4.6", 32.826, 25.091),
    ("cube grid:21x21 (441)", "4.7", 452.468, 187.233),
    ("sphere random:100", "4.8", 104.161, 102.194),
    ("sphere random:400", "4.9", 282.767, 211.797),
    ("sphere grid:9x9 (81)", "4.10", 100.098, 92.377),
    ("sphere grid:21x21 (441)", "4.11", 392.131, 252.690),
    ("block random:100", "4.12", 44.338, 45.385),
    ("block random:400", "4.13", 97.060, 102.572),
    ("block grid:13x8 (104)", "4.14", 77.450, 56.299),
    ("block grid:26x16 (416)", "4.15", 396.337, 194.781),
    ("bunny random:100", "4.16", 577.707, 724.346),
    ("bunny random:400", "4.17", 1062.393, 1415.850),
    ("bunny grid:10x8 (80)", "4.18", 489.035, 670.110),
    ("bunny grid:23x18 (414)", "4.19", 1128.900, 1347.482),
];

/// The thesis's proposed / modified Hierholzer time ratio on `case` (a
/// name of [`thesis_cases`]) and the table it comes from.
pub fn thesis_ratio(case: &str) -> Option<(&'static str, f64)> {
    THESIS_TIMES
        .iter()
        .find(|t| t.0 == case)
        .map(|&(_, table, mh, p)| (table, p / mh))
}

/// The bench's summary: per case, proposed's and modified Hierholzer's
/// planning times (seconds), their ratio, whether it meets the issue's
/// target (at most 0.5), and the thesis's ratio on the same case.
pub fn ratio_summary(ratios: &[(String, f64, f64)], repeats: usize) -> String {
    let mut s = format!(
        "planning time, proposed / modified-hierholzer (thread CPU time, fastest of {repeats}; \
         the thesis's ratio from its table):\n"
    );
    for (case, p, m) in ratios {
        let ratio = if *m > 0.0 { p / m } else { f64::NAN };
        let thesis = thesis_ratio(case)
            .map(|(t, r)| format!("   thesis {r:.2} (Table {t})"))
            .unwrap_or_default();
        s.push_str(&format!(
            "  {case:<24} {:8.2} ms / {:8.2} ms = {ratio:.2}{}{thesis}\n",
            p * 1e3,
            m * 1e3,
            if ratio <= 0.5 {
                " (<= 0.5)"
            } else {
                "         "
            },
        ));
    }
    s
}

/// The thesis's 16 cases: (name, solid, cells). Grid counts are cells over
/// the whole box: cube 8x8 and 21x21, sphere 9x9 and 21x21, holed block
/// 13x8 = 104 and 26x16 = 416 (65 x 40 mm block), bunny 10x8 = 80 and
/// 23x18 = 414 (86.4 x 66.9 mm box: square cells of 8.6 and 3.75 mm).
/// `bunny` is the STL mesh (None leaves the bunny cases out).
pub fn thesis_cases(bunny: Option<&Solid>, seed: u64) -> Vec<(String, Solid, CellSpec)> {
    let r = |n| CellSpec::Random { count: n, seed };
    let g = |nx, ny| CellSpec::Grid { nx, ny };
    let mut v = vec![
        ("cube random:100".to_string(), Solid::cube(30.0), r(100)),
        ("cube random:400".into(), Solid::cube(30.0), r(400)),
        ("cube grid:8x8 (64)".into(), Solid::cube(30.0), g(8, 8)),
        ("cube grid:21x21 (441)".into(), Solid::cube(30.0), g(21, 21)),
        ("sphere random:100".into(), Solid::sphere(20.0), r(100)),
        ("sphere random:400".into(), Solid::sphere(20.0), r(400)),
        ("sphere grid:9x9 (81)".into(), Solid::sphere(20.0), g(9, 9)),
        (
            "sphere grid:21x21 (441)".into(),
            Solid::sphere(20.0),
            g(21, 21),
        ),
        ("block random:100".into(), Solid::holed_block(), r(100)),
        ("block random:400".into(), Solid::holed_block(), r(400)),
        (
            "block grid:13x8 (104)".into(),
            Solid::holed_block(),
            g(13, 8),
        ),
        (
            "block grid:26x16 (416)".into(),
            Solid::holed_block(),
            g(26, 16),
        ),
    ];
    if let Some(b) = bunny {
        v.push(("bunny random:100".into(), b.clone(), r(100)));
        v.push(("bunny random:400".into(), b.clone(), r(400)));
        v.push(("bunny grid:10x8 (80)".into(), b.clone(), g(10, 8)));
        v.push(("bunny grid:23x18 (414)".into(), b.clone(), g(23, 18)));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_thesis_case_has_the_thesis_times() {
        let bunny = Solid::cube(1.0);
        let cases = thesis_cases(Some(&bunny), 7);
        assert_eq!(cases.len(), THESIS_TIMES.len());
        for ((name, _, _), t) in cases.iter().zip(THESIS_TIMES.iter()) {
            assert_eq!(name, t.0, "the table follows the cases' order");
            assert!(thesis_ratio(name).is_some());
        }
        assert_eq!(thesis_ratio("cube random:1000"), None);
    }

    #[test]
    fn thesis_ratios_are_the_tables() {
        // by hand: Table 4.18, 670.110 s / 489.035 s; Table 4.7, 187.233 s
        // / 452.468 s
        let (t, r) = thesis_ratio("bunny grid:10x8 (80)").unwrap();
        assert_eq!(t, "4.18");
        assert!((r - 1.3703).abs() < 1e-4, "{r}");
        let (t, r) = thesis_ratio("cube grid:21x21 (441)").unwrap();
        assert_eq!(t, "4.7");
        assert!((r - 0.4138).abs() < 1e-4, "{r}");
    }

    #[test]
    fn the_summary_marks_the_target_and_names_the_table() {
        let s = ratio_summary(
            &[
                ("cube grid:21x21 (441)".into(), 0.0025, 0.005),
                ("bunny grid:10x8 (80)".into(), 0.030, 0.040),
                ("my case".into(), 0.001, 0.0),
            ],
            3,
        );
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines.len(), 4, "{s}");
        assert!(lines[0].contains("fastest of 3"));
        assert!(
            lines[1].contains("2.50 ms /     5.00 ms = 0.50 (<= 0.5)"),
            "{}",
            lines[1]
        );
        assert!(
            lines[1].ends_with("thesis 0.41 (Table 4.7)"),
            "{}",
            lines[1]
        );
        assert!(lines[2].contains("= 0.75 "), "{}", lines[2]);
        assert!(!lines[2].contains("<= 0.5"));
        assert!(
            lines[2].ends_with("thesis 1.37 (Table 4.18)"),
            "{}",
            lines[2]
        );
        assert!(lines[3].contains("= NaN") && !lines[3].contains("thesis"));
    }
}
