//! Planning the thesis's built-in cases with every algorithm (thick layers
//! to keep debug builds quick): walks are valid, continuous, U-turn-free
//! where the algorithm promises it; grids repeat exactly; identities persist.

use gcz_planner::plan::{algorithms, build_geometry, file_sizes, plan_layers, to_path_file};
use gcz_planner::{CellSpec, Solid};
use gcz_traverse::validate;

fn cases() -> Vec<(&'static str, Solid, CellSpec)> {
    vec![
        (
            "cube random",
            Solid::cube(30.0),
            CellSpec::Random {
                count: 100,
                seed: 7,
            },
        ),
        (
            "cube grid",
            Solid::cube(30.0),
            CellSpec::Grid { nx: 8, ny: 8 },
        ),
        (
            "sphere random",
            Solid::sphere(20.0),
            CellSpec::Random {
                count: 100,
                seed: 1,
            },
        ),
        (
            "sphere grid",
            Solid::sphere(20.0),
            CellSpec::Grid { nx: 9, ny: 9 },
        ),
        (
            "block random",
            Solid::holed_block(),
            CellSpec::Random {
                count: 100,
                seed: 2,
            },
        ),
        (
            "block grid",
            Solid::holed_block(),
            CellSpec::Grid { nx: 13, ny: 8 },
        ),
    ]
}

#[test]
fn every_algorithm_gives_valid_walks() {
    let algs = algorithms();
    assert_eq!(algs.len(), 7, "{algs:?}");
    for (name, solid, cells) in cases() {
        let geoms = build_geometry(&solid, &cells, 1.0).unwrap();
        assert!(geoms.len() >= 30, "{name}: {} layers", geoms.len());
        for alg in &algs {
            let plan = plan_layers(&geoms, alg).unwrap();
            for l in &plan.layers {
                validate(&l.graph, &l.walk)
                    .unwrap_or_else(|e| panic!("{name} {alg} z={}: {e}", l.z));
                let m = &l.metrics;
                // continuous algorithms: one travel between islands only
                if matches!(
                    *alg,
                    "hierholzer" | "modified-hierholzer" | "yaman" | "converter" | "proposed"
                ) {
                    assert_eq!(m.fast_travels + 1, m.islands, "{name} {alg} z={}", l.z);
                }
                if matches!(*alg, "modified-hierholzer" | "converter" | "proposed") {
                    // the Voronoi layer graphs have no node of degree 1
                    assert_eq!(m.u_turns, 0, "{name} {alg} z={}", l.z);
                }
            }
            assert_eq!(
                plan.totals.fast_travels,
                plan.totals.fast_travels_in_layers + plan.layers.len()
            );
        }
    }
}

#[test]
fn grid_cells_on_a_prism_repeat_exactly() {
    for (solid, cells) in [
        (Solid::cube(30.0), CellSpec::Grid { nx: 8, ny: 8 }),
        (Solid::holed_block(), CellSpec::Grid { nx: 26, ny: 16 }),
    ] {
        let geoms = build_geometry(&solid, &cells, 0.5).unwrap();
        for g in &geoms[1..] {
            assert_eq!(g.numbers, geoms[0].numbers);
            assert_eq!(g.graph.nodes, geoms[0].graph.nodes);
            assert_eq!(g.graph.edges, geoms[0].graph.edges);
        }
        for alg in ["proposed", "modified-hierholzer"] {
            let plan = plan_layers(&geoms, alg).unwrap();
            let pf = to_path_file(&plan, 3).unwrap();
            let (sizes, _, _) = file_sizes(&pf).unwrap();
            assert_eq!(sizes.repeated_layers, geoms.len() - 1, "{alg}");
            assert!(sizes.paths * 20 < sizes.paths_no_25d);
        }
    }
}

/// The grid geometry is built from one layer and copied for prisms; this
/// checks that building every layer for real gives the same graphs.
#[test]
fn prism_copy_matches_real_slicing() {
    let solid = Solid::holed_block();
    let b = solid.bbox();
    let cells = gcz_planner::Cells::new(&CellSpec::Grid { nx: 13, ny: 8 }, b.min, b.max);
    let zs = [0.05, 7.35, 20.05, 34.95];
    let secs = solid.sections(&zs);
    let first = gcz_planner::layer::build(&secs[0], &cells.diagram(zs[0]), &cells).unwrap();
    for (s, z) in secs.iter().zip(zs) {
        let g = gcz_planner::layer::build(s, &cells.diagram(z), &cells).unwrap();
        assert_eq!(g.nodes, first.nodes);
        assert_eq!(g.edges, first.edges);
    }
}

#[test]
fn node_identities_persist_between_layers() {
    let solid = Solid::cube(30.0);
    let geoms = build_geometry(
        &solid,
        &CellSpec::Random {
            count: 100,
            seed: 7,
        },
        0.1,
    )
    .unwrap();
    let mut kept = 0usize;
    let mut total = 0usize;
    for w in geoms.windows(2) {
        let prev: std::collections::HashMap<_, _> = w[0]
            .graph
            .nodes
            .iter()
            .zip(&w[0].numbers)
            .map(|(n, &num)| (n.0, num))
            .collect();
        for (n, &num) in w[1].graph.nodes.iter().zip(&w[1].numbers) {
            total += 1;
            if let Some(&p) = prev.get(&n.0) {
                assert_eq!(p, num, "a surviving node changed its number");
                kept += 1;
            }
        }
    }
    // random cells move their corners on every layer, but most keep their identity
    assert!(kept * 100 >= total * 90, "{kept} of {total}");
    // numbers stay compact: no layer uses numbers far beyond its node count
    for g in &geoms {
        let max = *g.numbers.iter().max().unwrap() as usize;
        assert!(
            max < 2 * g.numbers.len(),
            "max number {max} for {} nodes",
            g.numbers.len()
        );
    }
}

#[test]
fn proposed_reuses_unchanged_layers() {
    // the proposed walk of a repeated grid layer is the previous walk
    let geoms = build_geometry(&Solid::cube(30.0), &CellSpec::Grid { nx: 8, ny: 8 }, 1.0).unwrap();
    let plan = plan_layers(&geoms, "proposed").unwrap();
    for w in plan.layers.windows(2) {
        assert_eq!(w[0].walk, w[1].walk);
    }
}

#[test]
fn bad_layer_height_is_an_error() {
    assert!(build_geometry(&Solid::cube(30.0), &CellSpec::Grid { nx: 2, ny: 2 }, 0.0).is_err());
    assert!(build_geometry(
        &Solid::cube(30.0),
        &CellSpec::Grid { nx: 2, ny: 2 },
        f64::NAN
    )
    .is_err());
    assert!(build_geometry(&Solid::cube(30.0), &CellSpec::Grid { nx: 2, ny: 2 }, 1e-6).is_err());
    assert!(plan_layers(&[], "nope").is_err());
    // too many nodes over the print: refused, not allocated
    let e = build_geometry(
        &Solid::cube(30.0),
        &CellSpec::Grid { nx: 400, ny: 400 },
        0.1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("nodes"), "{e}");
}

#[test]
fn solid_base_layers_use_the_dense_cells() {
    use gcz_planner::plan::build_geometry_with;
    let base = CellSpec::Grid { nx: 30, ny: 30 };
    let solid = Solid::cube(30.0);
    let geoms = build_geometry_with(
        &solid,
        &CellSpec::Random { count: 20, seed: 1 },
        1.0,
        &gcz_planner::plan::GeomOptions {
            base: Some((4, &base)),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(geoms.len(), 30);
    for g in &geoms[..4] {
        assert_eq!(g.graph.nodes.len(), 31 * 31);
    }
    assert!(geoms[4].graph.nodes.len() < 31 * 31 / 4);
    // numbering restarts at the change of pattern: the main part's numbers
    // stay compact
    for g in &geoms[4..] {
        assert!(*g.numbers.iter().max().unwrap() as usize <= 2 * g.numbers.len());
    }
    for alg in ["proposed", "modified-hierholzer"] {
        let plan = plan_layers(&geoms, alg).unwrap();
        for l in &plan.layers {
            validate(&l.graph, &l.walk).unwrap();
            assert_eq!(l.metrics.u_turns, 0);
        }
    }
}

#[test]
fn shells_join_the_graph() {
    use gcz_planner::plan::{build_geometry_with, GeomOptions};
    let opts = GeomOptions {
        shells: 2,
        shell_spacing: 0.5,
        ..Default::default()
    };
    for (solid, cells) in [
        (Solid::cube(30.0), CellSpec::Grid { nx: 8, ny: 8 }),
        (
            Solid::holed_block(),
            CellSpec::Random { count: 60, seed: 4 },
        ),
        (Solid::sphere(20.0), CellSpec::Random { count: 60, seed: 4 }),
    ] {
        let plain = build_geometry(&solid, &cells, 2.0).unwrap();
        let geoms = build_geometry_with(&solid, &cells, 2.0, &opts).unwrap();
        assert_eq!(plain.len(), geoms.len());
        for (p, g) in plain.iter().zip(&geoms) {
            assert!(g.graph.nodes.len() > p.graph.nodes.len());
            // the cell faces still tile the section
            let area: f64 = g
                .graph
                .cells
                .iter()
                .map(|c| {
                    let pts: Vec<_> = c
                        .nodes
                        .iter()
                        .map(|&n| g.graph.nodes[n as usize].1)
                        .collect();
                    gcz_planner::geom::ring_area(&pts)
                })
                .sum();
            let pa: f64 = p
                .graph
                .cells
                .iter()
                .map(|c| {
                    let pts: Vec<_> = c
                        .nodes
                        .iter()
                        .map(|&n| p.graph.nodes[n as usize].1)
                        .collect();
                    gcz_planner::geom::ring_area(&pts)
                })
                .sum();
            assert!((area - pa).abs() < 1e-6 * pa, "{area} vs {pa}");
        }
        for alg in ["proposed", "modified-hierholzer", "converter"] {
            let plan = plan_layers(&geoms, alg).unwrap();
            for l in &plan.layers {
                validate(&l.graph, &l.walk).unwrap();
                assert_eq!(l.metrics.u_turns, 0, "{} {alg}", solid.name());
                assert_eq!(l.metrics.fast_travels + 1, l.metrics.islands);
            }
        }
    }
    // a prism keeps its 2.5D lines with shells
    let geoms = build_geometry_with(
        &Solid::cube(30.0),
        &CellSpec::Grid { nx: 8, ny: 8 },
        1.0,
        &opts,
    )
    .unwrap();
    let plan = plan_layers(&geoms, "proposed").unwrap();
    let (sizes, _, _) = file_sizes(&to_path_file(&plan, 3).unwrap()).unwrap();
    assert_eq!(sizes.repeated_layers, geoms.len() - 1);
}
