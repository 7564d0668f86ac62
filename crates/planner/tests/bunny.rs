//! Slicing the Stanford bunny from the shared corpus (skipped when absent, unless GCZ_REQUIRE_CORPUS is set).

use gcz_planner::Mesh;

fn bunny() -> Option<Mesh> {
    let p = gcz_testkit::corpus_file("bunny", "stl/stanford_bunny_JerryAZR.stl")?;
    let bytes = std::fs::read(&p).unwrap();
    let mut m = Mesh::from_stl_bytes(&bytes).expect("the corpus bunny parses");
    m.to_origin();
    Some(m)
}

#[test]
fn bunny_slices_are_closed_and_islands_appear_at_the_ears() {
    let Some(m) = bunny() else {
        return;
    };
    let h = m.bbox.max[2];
    assert!((h - 85.6).abs() < 0.1, "height {h}");
    let zs: Vec<f64> = (0..(h / 0.1) as usize)
        .map(|k| (k as f64 + 0.5) * 0.1)
        .collect();
    let secs = m.sections(&zs);
    let mut islands = Vec::new();
    for s in &secs {
        assert_eq!(s.open_chains, 0, "open chain at z={}", s.z);
        let outer = s.rings.iter().filter(|r| r.area() > 0.0).count();
        islands.push(outer);
        for r in &s.rings {
            assert!(r.pts.len() >= 3);
            assert_eq!(r.pts.len(), r.vertex_ids.len());
        }
    }
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    for (k, &n) in islands.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.2 == n => r.1 = k,
            _ => runs.push((k, k, n)),
        }
    }
    for r in &runs {
        eprintln!("z {:.2}..{:.2}: {} islands", zs[r.0], zs[r.1], r.2);
    }
    let at = |z: f64| islands[(z / 0.1) as usize];
    // body: one island; ears (z ~ 70..82 mm): two
    assert_eq!(at(40.0), 1);
    for z in [70.0, 75.0, 80.0, 82.0] {
        assert_eq!(at(z), 2, "z = {z}");
    }
    assert_eq!(at(84.0), 1);
}

#[test]
fn bunny_layer_graphs_cover_the_sections() {
    let Some(m) = bunny() else {
        return;
    };
    let b = m.bbox;
    let solid = gcz_planner::Solid::Mesh(m);
    for spec in [
        gcz_planner::CellSpec::Random {
            count: 100,
            seed: 3,
        },
        gcz_planner::CellSpec::Grid { nx: 23, ny: 18 },
    ] {
        let cells = gcz_planner::Cells::new(&spec, b.min, b.max);
        for z in [0.25, 10.05, 40.05, 52.05, 68.25, 75.05, 85.55] {
            let sec = &solid.sections(&[z])[0];
            let g = gcz_planner::layer::build(sec, &cells.diagram(z), &cells).unwrap();
            let area: f64 = g
                .cells
                .iter()
                .map(|c| {
                    let p: Vec<_> = c.nodes.iter().map(|&n| g.nodes[n as usize].1).collect();
                    gcz_planner::geom::ring_area(&p)
                })
                .sum();
            let want: f64 = sec.rings.iter().map(|r| r.area()).sum();
            assert!(
                (area - want).abs() <= 1e-6 * want.max(1.0),
                "{spec:?} z={z}: {area} vs {want}"
            );
            let mut deg = vec![0; g.nodes.len()];
            for e in &g.edges {
                deg[e.a as usize] += 1;
                deg[e.b as usize] += 1;
            }
            assert!(deg.iter().all(|&d| d >= 2), "dangling node at z={z}");
        }
    }
}

/// `proposed` layer after layer on the bunny's grid cases, at the bench's
/// layer height and a coarse one (more change from layer to layer):
/// every layer's walk is a valid double tracing of its graph, with no
/// U-turn and one travel per extra island.
#[test]
fn proposed_walks_of_the_bunny_grids_are_valid() {
    let Some(m) = bunny() else {
        return;
    };
    let solid = gcz_planner::Solid::Mesh(m);
    for spec in [
        gcz_planner::CellSpec::Grid { nx: 10, ny: 8 },
        gcz_planner::CellSpec::Grid { nx: 23, ny: 18 },
    ] {
        for lh in [0.1, 0.4] {
            let geoms = gcz_planner::plan::build_geometry(&solid, &spec, lh).unwrap();
            let p = gcz_planner::plan::plan_layers(&geoms, "proposed").unwrap();
            assert_eq!(p.layers.len(), geoms.len());
            for l in &p.layers {
                gcz_traverse::validate(&l.graph, &l.walk)
                    .unwrap_or_else(|e| panic!("{spec:?} z={}: {e}", l.z));
                assert_eq!(l.metrics.u_turns, 0, "{spec:?} z={}", l.z);
                assert_eq!(
                    l.metrics.fast_travels,
                    l.metrics.islands.saturating_sub(1),
                    "{spec:?} z={}",
                    l.z
                );
            }
        }
    }
}
