//! Meshes whose sections meet the cell walls in degenerate ways: a section
//! vertex exactly on a wall, or exactly at a grid node. The first is the
//! crash `fuzz/regressions/stl_plan/` keeps: a closed mesh of
//! two apexes and three hexagonal rings whose bottom apex is pulled 50 mm
//! out sideways; sliced at 5 mm with a 2 x 2 grid, the layer at z = 7.5 has
//! a section vertex at (30, 8.66...), exactly the grid's middle node, and
//! the crossing rule then put that node inside the solid for one of its
//! walls and outside for another (an edge to no node: index out of bounds).
use gcz_planner::plan::{
    build_geometry, build_geometry_noting, build_geometry_outline, plan_layers, GeomOptions,
};
use gcz_planner::{CellSpec, Mesh, Solid};
use gcz_traverse::validate;

#[path = "support/closed_mesh.rs"]
mod support;
use support::closed_mesh_stl as mesh;

/// The whole mesh.
fn closed_mesh(moves: &[u8], scale: f32) -> Vec<u8> {
    mesh(moves, scale, |_| true)
}

fn plan_ok(stl: &[u8], cells: &CellSpec, layer_height: f64) -> usize {
    let mut m = Mesh::from_stl_bytes(stl).unwrap();
    m.to_origin();
    let solid = Solid::Mesh(m);
    let geoms = build_geometry(&solid, cells, layer_height).unwrap();
    let plan = plan_layers(&geoms, "proposed").unwrap();
    for l in &plan.layers {
        validate(&l.graph, &l.walk).unwrap();
        assert_eq!(l.metrics.u_turns, 0, "z={}", l.z);
    }
    plan.layers.len()
}

#[test]
fn a_section_vertex_at_the_grid_node_is_planned() {
    // the fuzz input 0x90 0x04: scale 100, vertex 0's x moved +0.5 mm
    let stl = closed_mesh(&[4], 100.0);
    assert_eq!(plan_ok(&stl, &CellSpec::Grid { nx: 2, ny: 2 }, 5.0), 8);
    // and at every layer height that puts a layer near z = 7.5
    for lh in [2.5, 3.0, 7.5, 15.0] {
        assert!(plan_ok(&stl, &CellSpec::Grid { nx: 2, ny: 2 }, lh) > 0);
    }
}

#[test]
fn sections_with_vertices_on_the_walls_are_planned() {
    // the unmoved mesh: ring vertices at y = +-8.66 and x = +-5, +-10;
    // grids whose walls go through them (2 x 2: the walls at x = 10,
    // y = 8.66 after the move to the origin) and others
    let stl = closed_mesh(&[], 1.0);
    for (nx, ny) in [(2, 2), (4, 2), (2, 4), (4, 4), (3, 3)] {
        let n = plan_ok(&stl, &CellSpec::Grid { nx, ny }, 1.25);
        assert_eq!(n, 32, "grid {nx}x{ny}");
    }
}

#[test]
fn a_mesh_open_on_every_layer_is_refused_with_a_reason() {
    // no apex fans and every other triangle of the bands (face i of side
    // s is 6 s + k: k = 0, 1 the fans, 2-5 the bands): what is left is
    // 20 mm tall, and each of its 20 layers has its outline in pieces
    // (gaps 10 mm wide: nothing to close)
    let stl = mesh(&[], 1.0, |i| i % 6 == 2 || i % 6 == 4);
    let open_mesh = |stl: &[u8], radius: f64| {
        let mut m = Mesh::from_stl_bytes(stl).unwrap();
        m.to_origin();
        m.closing_radius = radius;
        Solid::Mesh(m)
    };
    let e = build_geometry(&open_mesh(&stl, 0.0), &CellSpec::Grid { nx: 2, ny: 2 }, 1.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not a closed surface") && e.contains("on 20 of 20 layers"),
        "{e}"
    );
    assert!(e.contains("gaps up to 0 mm closed"), "{e}");
    // one triangle missing (face 2: side 0's band between z = 10 and 20):
    // without closing, the outline of the ten layers it crosses is left
    // out and reported, the rest is planned
    let stl = mesh(&[], 1.0, |i| i != 2);
    let (geoms, open) = build_geometry_noting(
        &open_mesh(&stl, 0.0),
        &CellSpec::Grid { nx: 2, ny: 2 },
        1.0,
        &GeomOptions::default(),
    )
    .unwrap();
    assert_eq!(geoms.len(), 30);
    let open = open.expect("reported");
    assert_eq!(open.layers, 10);
    assert!((open.first_z - 10.5).abs() < 1e-9, "{}", open.first_z);
    assert_eq!(open.first_layer, 11);
    // the missing triangle's chord at z = 10.5 (the mesh's side is 10 mm;
    // the triangle narrows to nothing at its top)
    assert!(
        open.first_piece.gap > 9.0 && open.first_piece.gap < 10.0,
        "{open:?}"
    );
    // with the default closing radius (2 mm) the layers where the missing
    // triangle is narrower than that are closed and planned: z = 18.5 and
    // 19.5, where its chord is 1.5 and 0.5 mm
    let (geoms, outline) = build_geometry_outline(
        &open_mesh(&stl, 2.0),
        &CellSpec::Grid { nx: 2, ny: 2 },
        1.0,
        &GeomOptions::default(),
    )
    .unwrap();
    assert_eq!(geoms.len(), 32);
    assert_eq!(outline.open.map(|o| o.layers), Some(8));
    let c = outline.closed.expect("closed");
    assert_eq!((c.layers, c.gaps), (2, 2));
    assert!(
        (c.first_z - 18.5).abs() < 1e-9 && (c.widest - 1.5).abs() < 1e-3,
        "{c:?}"
    );
    assert_eq!(plan_ok(&stl, &CellSpec::Grid { nx: 2, ny: 2 }, 1.0), 32);
    // a closed surface reports nothing
    let mut m = Mesh::from_stl_bytes(&closed_mesh(&[], 1.0)).unwrap();
    m.to_origin();
    let cells = CellSpec::Grid { nx: 2, ny: 2 };
    let (_, open) =
        build_geometry_noting(&Solid::Mesh(m), &cells, 1.0, &GeomOptions::default()).unwrap();
    assert_eq!(open, None);
}
