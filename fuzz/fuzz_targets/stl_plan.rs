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

const RINGS: usize = 3;
const SIDES: usize = 6;

/// Vertices 0 (bottom apex), 1..=RINGS*SIDES (ring r, side s at
/// 1 + r*SIDES + s), then the top apex; outward-facing triangles.
fn closed_mesh(moves: &[u8], scale: f32) -> (Vec<[f32; 3]>, Vec<[usize; 3]>) {
    let mut v = vec![[0.0, 0.0, 0.0]];
    for r in 0..RINGS {
        for s in 0..SIDES {
            let a = s as f32 * std::f32::consts::TAU / SIDES as f32;
            v.push([10.0 * a.cos(), 10.0 * a.sin(), 10.0 * (r + 1) as f32]);
        }
    }
    v.push([0.0, 0.0, 10.0 * (RINGS + 1) as f32]);
    for (p, m) in v.iter_mut().zip(moves.chunks(3)) {
        for (c, &d) in p.iter_mut().zip(m) {
            *c = (*c + f32::from(d as i8) / 8.0) * scale;
        }
    }
    let top = v.len() - 1;
    let at = |r: usize, s: usize| 1 + r * SIDES + s % SIDES;
    let mut f = Vec::new();
    for s in 0..SIDES {
        f.push([0, at(0, s + 1), at(0, s)]);
        f.push([top, at(RINGS - 1, s), at(RINGS - 1, s + 1)]);
        for r in 0..RINGS - 1 {
            f.push([at(r, s), at(r, s + 1), at(r + 1, s + 1)]);
            f.push([at(r, s), at(r + 1, s + 1), at(r + 1, s)]);
        }
    }
    (v, f)
}

fn binary_stl(v: &[[f32; 3]], f: &[[usize; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(f.len() as u32).to_le_bytes());
    for t in f {
        b.extend_from_slice(&[0u8; 12]);
        for &i in t {
            for c in v[i] {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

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
    let (v, f) = closed_mesh(moves, scale);
    let Ok(mut mesh) = Mesh::from_stl_bytes(&binary_stl(&v, &f)) else {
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
