//! Fuzz `gcz plan --stl`'s path. The STL reader gets the raw bytes; then a
//! closed mesh (two apexes and three rings of six vertices, 36 triangles)
//! has its first vertices moved by the bytes (three a vertex, up to more
//! than its own size) and scaled by the first byte's top bits (1, 0.01,
//! 100 or 1e6: the moved vertices fly far out or collapse), so that it
//! folds, self-intersects, turns inside out or degenerates; it is
//! written as a binary STL, read back, sliced into at most eight layers,
//! cut into a few cells and planned with proposed. Nothing may panic, and
//! every layer's walk must validate; a mesh the reader or the geometry
//! refuses is an error, not a crash.
#![no_main]

use gcz_planner::plan::{build_geometry, plan_layers};
use gcz_planner::{CellSpec, Mesh, Solid};
use gcz_traverse::validate;
use libfuzzer_sys::fuzz_target;

#[path = "../../crates/planner/tests/support/closed_mesh.rs"]
mod closed_mesh;

fuzz_target!(|data: &[u8]| {
    if data.len() > 1 << 14 {
        return;
    }
    // the reader on the bytes as they are (ASCII or binary)
    let _ = Mesh::from_stl_bytes(data);
    let Some((&sel, moves)) = data.split_first() else {
        return;
    };
    let scale = [1.0, 0.01, 100.0, 1e6][(sel >> 6) as usize];
    let stl = closed_mesh::closed_mesh_stl(moves, scale, |_| true);
    let Ok(mut mesh) = Mesh::from_stl_bytes(&stl) else {
        return;
    };
    mesh.to_origin();
    let solid = Solid::Mesh(mesh);
    let b = solid.bbox();
    let h = b.max[2] - b.min[2];
    if !(h.is_finite() && h > 0.0) {
        return;
    }
    let cells = match sel % 3 {
        0 => CellSpec::Grid { nx: 2, ny: 2 },
        1 => CellSpec::Grid { nx: 3, ny: 1 },
        _ => CellSpec::Random {
            count: 1 + (sel as usize >> 2) % 6,
            seed: u64::from(sel),
        },
    };
    let Ok(geoms) = build_geometry(&solid, &cells, h / 8.0) else {
        return;
    };
    let Ok(plan) = plan_layers(&geoms, "proposed") else {
        return;
    };
    for l in &plan.layers {
        validate(&l.graph, &l.walk).unwrap();
    }
});
