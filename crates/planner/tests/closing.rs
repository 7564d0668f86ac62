//! Closing the gaps of almost closed meshes, made from the corpus bunny
//! (`stl/stanford_bunny_JerryAZR.stl`; skipped when the corpus is absent,
//! a failure under GCZ_REQUIRE_CORPUS=1): three triangles deleted, or a
//! crack (half the triangles moved off their neighbours' vertices).

use gcz_planner::closing::{OpenPiece, GAP_TAG};
use gcz_planner::plan::{build_geometry_outline, plan_layers, GeomOptions};
use gcz_planner::{CellSpec, Mesh, Section, Solid};

/// The corpus bunny's binary STL (84-byte header + 50 bytes a triangle).
fn bunny_stl() -> Option<Vec<u8>> {
    let p = gcz_testkit::corpus_file("closing", "stl/stanford_bunny_JerryAZR.stl")?;
    Some(std::fs::read(p).unwrap())
}

/// The triangles deleted: three far apart in the file.
pub const DELETED: [usize; 3] = [10_000, 30_000, 50_000];

/// (layer, triangle) pairs where a plane of `z` crosses a deleted triangle
/// of the mesh moved to the origin (a vertex at or above the plane and one
/// below, the slicer's rule), from the STL's own numbers.
fn crossings(stl: &[u8], z: &[f64]) -> Vec<(usize, usize)> {
    let n = u32::from_le_bytes(stl[80..84].try_into().unwrap()) as usize;
    let f = |o: usize| f32::from_le_bytes(stl[o..o + 4].try_into().unwrap()) as f64;
    let zmin = (0..n)
        .flat_map(|i| (0..3).map(move |v| 84 + 50 * i + 12 + 12 * v + 8))
        .map(f)
        .fold(f64::INFINITY, f64::min);
    let mut out = Vec::new();
    for (k, &h) in z.iter().enumerate() {
        for &t in &DELETED {
            let above: Vec<bool> = (0..3)
                .map(|v| f(84 + 50 * t + 12 + 12 * v + 8) - zmin >= h)
                .collect();
            if above.iter().any(|&a| a) && !above.iter().all(|&a| a) {
                out.push((k, t));
            }
        }
    }
    out
}

/// A binary STL without the triangles `del` (the bytes of the others
/// unchanged).
fn without(stl: &[u8], del: &[usize]) -> Vec<u8> {
    let n = u32::from_le_bytes(stl[80..84].try_into().unwrap()) as usize;
    let mut out = stl[..80].to_vec();
    out.extend_from_slice(&((n - del.len()) as u32).to_le_bytes());
    for i in 0..n {
        if !del.contains(&i) {
            out.extend_from_slice(&stl[84 + 50 * i..84 + 50 * (i + 1)]);
        }
    }
    out
}

fn mesh(stl: &[u8], radius: f64) -> Mesh {
    let mut m = Mesh::from_stl_bytes(stl).unwrap();
    m.to_origin();
    m.closing_radius = radius;
    m
}

fn zs(m: &Mesh, lh: f64) -> Vec<f64> {
    let h = m.bbox.max[2];
    (0..(h / lh) as usize)
        .map(|k| (k as f64 + 0.5) * lh)
        .collect()
}

fn area(s: &Section) -> f64 {
    s.rings.iter().map(|r| r.area()).sum()
}

fn y_extent(s: &Section) -> f64 {
    let ys = s.rings.iter().flat_map(|r| r.pts.iter().map(|p| p[1]));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    (hi - lo).max(0.0)
}

#[test]
fn three_missing_triangles_are_closed_and_the_layers_keep_their_area() {
    let Some(stl) = bunny_stl() else {
        return;
    };
    let closed = mesh(&stl, 0.0);
    let z = zs(&closed, 0.1);
    let whole = closed.sections(&z);
    let holed = without(&stl, &DELETED);
    // without closing: the layers through the holes lose their outline
    let open = mesh(&holed, 0.0).sections(&z);
    let lost: Vec<usize> = (0..z.len()).filter(|&k| open[k].open_chains > 0).collect();
    let cross = crossings(&stl, &z);
    let mut expect: Vec<usize> = cross.iter().map(|c| c.0).collect();
    expect.dedup();
    // 11 layers (2026-12-22): every layer a deleted triangle crosses
    assert_eq!(lost, expect);
    for &k in &lost {
        assert!(open[k].rings.len() < whole[k].rings.len(), "z={}", z[k]);
        // the warning's gap: a missing triangle is about 1 mm across
        for p in &open[k].open_pieces {
            assert!(p.gap > 0.0 && p.gap < 2.0, "z={}: {p:?}", z[k]);
        }
    }
    // with the default radius (2 mm): no layer loses a piece, the rings
    // are the intact mesh's, and the area is the intact mesh's (a gap
    // closes with the very chord the missing triangle had)
    let fixed = mesh(&holed, gcz_planner::closing::DEFAULT_CLOSING_RADIUS_MM).sections(&z);
    let mut gaps = 0;
    for k in 0..z.len() {
        let (a, b) = (&whole[k], &fixed[k]);
        assert_eq!(b.open_chains, 0, "z={}: {:?}", z[k], b.open_pieces);
        assert_eq!(b.rings.len(), a.rings.len(), "z={}", z[k]);
        let (aa, ab) = (area(a), area(b));
        assert!(
            (aa - ab).abs() <= 1e-9 * aa.abs().max(1.0),
            "z={}: area {ab} against {aa}",
            z[k]
        );
        gaps += b.gaps_closed;
        assert_eq!(b.gaps_closed > 0, lost.contains(&k), "z={}", z[k]);
        let tagged = b
            .rings
            .iter()
            .flat_map(|r| &r.edge_ids)
            .filter(|&&e| e & GAP_TAG != 0)
            .count();
        assert_eq!(tagged, b.gaps_closed);
    }
    // one gap for each layer a missing triangle crosses
    assert_eq!(gaps, cross.len());
}

#[test]
fn a_crack_closes_with_the_default_radius_and_not_without_one() {
    let Some(stl) = bunny_stl() else {
        return;
    };
    // a crack: the triangles whose first vertex has x above the middle
    // get their own copies of their vertices, moved 0.01 mm along +x
    let m = mesh(&stl, 0.0);
    let mid = 0.5 * m.bbox.max[0];
    let mut verts = m.verts.clone();
    let mut faces = m.faces.clone();
    let mut copy = std::collections::HashMap::new();
    for f in &mut faces {
        if m.verts[f[0] as usize][0] > mid {
            for i in f.iter_mut() {
                *i = *copy.entry(*i).or_insert_with(|| {
                    let mut v = m.verts[*i as usize];
                    v[0] += 0.01;
                    verts.push(v);
                    (verts.len() - 1) as u32
                });
            }
        }
    }
    let z = zs(&m, 0.1);
    let whole = m.sections(&z);
    let mut cracked = Mesh::new(verts, faces);
    cracked.closing_radius = 0.0;
    let open = cracked.sections(&z);
    let lost = open.iter().filter(|s| s.open_chains > 0).count();
    // 681 of 856 layers (2026-12-22)
    assert!(
        lost > z.len() / 2,
        "{lost} of {} layers lose pieces",
        z.len()
    );
    cracked.closing_radius = gcz_planner::closing::DEFAULT_CLOSING_RADIUS_MM;
    let fixed = cracked.sections(&z);
    for k in 0..z.len() {
        let (a, b) = (&whole[k], &fixed[k]);
        assert_eq!(b.open_chains, 0, "z={}: {:?}", z[k], b.open_pieces);
        assert_eq!(b.rings.len(), a.rings.len(), "z={}", z[k]);
        // half the section moved 0.01 mm along x: the area changes by at
        // most 0.01 mm times the section's extent in y (and the gaps,
        // 0.01 mm or so, are all that was closed)
        let tol = 0.01 * y_extent(a) + 1e-9;
        assert!(
            (area(a) - area(b)).abs() <= tol,
            "z={}: area {} against {} (tolerance {tol})",
            z[k],
            area(b),
            area(a)
        );
        assert!(b.widest_gap < 0.05, "z={}: {}", z[k], b.widest_gap);
    }
}

#[test]
fn the_closed_mesh_plans_like_the_intact_one() {
    let Some(stl) = bunny_stl() else {
        return;
    };
    let cells = CellSpec::Grid { nx: 10, ny: 8 };
    let opts = GeomOptions::default();
    let plan = |m: Mesh| {
        let (g, outline) = build_geometry_outline(&Solid::Mesh(m), &cells, 0.5, &opts).unwrap();
        let p = plan_layers(&g, "proposed").unwrap();
        for l in &p.layers {
            gcz_traverse::validate(&l.graph, &l.walk).unwrap();
            assert_eq!(l.metrics.u_turns, 0, "z={}", l.z);
        }
        (p, outline)
    };
    let (a, oa) = plan(mesh(&stl, 2.0));
    assert_eq!(oa.open, None);
    assert_eq!(oa.closed, None);
    let (b, ob) = plan(mesh(&without(&stl, &DELETED), 2.0));
    assert_eq!(ob.open, None, "no layer loses outline pieces");
    let closed = ob.closed.expect("gaps closed");
    let z: Vec<f64> = a.layers.iter().map(|l| l.z - 0.25).collect();
    let cross = crossings(&stl, &z);
    assert_eq!(closed.gaps, cross.len(), "{closed:?}");
    assert!(closed.widest > 0.1 && closed.widest < 2.0, "{closed:?}");
    assert_eq!(a.layers.len(), b.layers.len());
    for (la, lb) in a.layers.iter().zip(&b.layers) {
        assert_eq!(
            la.metrics.fast_travels, lb.metrics.fast_travels,
            "z={}",
            la.z
        );
    }
    // and with closing off, the planner says which layer and where
    let (_, oc) = build_geometry_outline(
        &Solid::Mesh(mesh(&without(&stl, &DELETED), 0.0)),
        &cells,
        0.5,
        &opts,
    )
    .unwrap();
    let o = oc.open.expect("open pieces reported");
    assert_eq!(o.layers, closed.layers);
    let OpenPiece { start, end, gap } = o.first_piece;
    assert!(
        gap > 0.0 && gap <= o.widest_gap && o.widest_gap < 2.0,
        "{o:?}"
    );
    assert!((o.first_z - (o.first_layer as f64 - 0.5) * 0.5).abs() < 1e-9);
    for p in [start, end] {
        assert!(
            p[0] >= 0.0 && p[0] <= 90.0 && p[1] >= 0.0 && p[1] <= 70.0,
            "{o:?}"
        );
    }
}

#[path = "support/closed_mesh.rs"]
mod support;

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
    /// The closed test mesh bent out of shape, with up to four triangles
    /// deleted, planned with any closing radius: no panic, and every
    /// planned layer's walk is valid (each wall exactly twice).
    #[test]
    fn meshes_with_missing_triangles_plan_soundly(
        moves in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..24),
        deleted in proptest::collection::vec(0usize..36, 1..5),
        radius in 0.0f64..5.0,
        scale in proptest::sample::select(vec![1.0f32, 0.1, 10.0]),
    ) {
        let stl = support::closed_mesh_stl(&moves, scale, |i| !deleted.contains(&i));
        let Ok(mut m) = Mesh::from_stl_bytes(&stl) else {
            return Ok(());
        };
        m.to_origin();
        m.closing_radius = radius;
        let h = m.bbox.max[2];
        let solid = Solid::Mesh(m);
        let cells = CellSpec::Grid { nx: 2, ny: 2 };
        let Ok((geoms, _)) = build_geometry_outline(&solid, &cells, h / 8.0, &GeomOptions::default()) else {
            return Ok(());
        };
        let plan = plan_layers(&geoms, "proposed").unwrap();
        for l in &plan.layers {
            gcz_traverse::validate(&l.graph, &l.walk).unwrap();
        }
    }
}
