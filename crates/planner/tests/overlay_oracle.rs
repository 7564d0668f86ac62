//! Cross-check of the planner's own overlay against the `i_overlay` crate:
//! the cell walls inside the section (clipped by i_overlay's string clip)
//! have the same total length as the graph's cell-wall edges.

use gcz_planner::layer::{build, EdgeKind};
use gcz_planner::{CellSpec, Cells, Solid};
use i_overlay::core::fill_rule::FillRule;
use i_overlay::float::clip::FloatClip;
use i_overlay::string::clip::ClipRule;

fn len(p: [f64; 2], q: [f64; 2]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

#[test]
fn wall_length_inside_matches_i_overlay() {
    for (solid, spec, zs) in [
        (
            Solid::cube(30.0),
            CellSpec::Random {
                count: 100,
                seed: 7,
            },
            vec![0.05, 15.0],
        ),
        (
            Solid::sphere(20.0),
            CellSpec::Random {
                count: 400,
                seed: 1,
            },
            vec![2.0, 20.0, 37.5],
        ),
        (
            Solid::sphere(20.0),
            CellSpec::Grid { nx: 9, ny: 9 },
            vec![5.05, 20.0],
        ),
        (
            Solid::holed_block(),
            CellSpec::Random {
                count: 100,
                seed: 2,
            },
            vec![1.0],
        ),
        (
            Solid::holed_block(),
            CellSpec::Grid { nx: 26, ny: 16 },
            vec![1.0],
        ),
    ] {
        let b = solid.bbox();
        let cells = Cells::new(&spec, b.min, b.max);
        for z in zs {
            let sec = &solid.sections(&[z])[0];
            let d = cells.diagram(z);
            let g = build(sec, &d, &cells).unwrap();
            let mine: f64 = g
                .edges
                .iter()
                .filter(|e| matches!(e.kind, EdgeKind::Cell { .. }))
                .map(|e| len(g.nodes[e.a as usize].1, g.nodes[e.b as usize].1))
                .sum();
            let lines: Vec<Vec<[f64; 2]>> = d
                .edges
                .iter()
                .map(|e| vec![d.verts[e.a as usize].1, d.verts[e.b as usize].1])
                .collect();
            let contours: Vec<Vec<[f64; 2]>> = sec.rings.iter().map(|r| r.pts.clone()).collect();
            let clipped = lines.clip_by_as::<i64>(
                &contours,
                FillRule::NonZero,
                ClipRule {
                    invert: false,
                    boundary_included: false,
                },
            );
            let theirs: f64 = clipped
                .iter()
                .map(|p| p.windows(2).map(|w| len(w[0], w[1])).sum::<f64>())
                .sum();
            let rel = (mine - theirs).abs() / theirs.max(1e-9);
            assert!(
                rel < 1e-6,
                "{} {spec:?} z={z}: {mine} vs {theirs}",
                solid.name()
            );
        }
    }
}
