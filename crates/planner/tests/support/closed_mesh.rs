//! A closed mesh to bend out of shape, shared by the planner's degenerate
//! mesh tests and the `stl_plan` fuzz target (which includes this file):
//! two apexes and three rings of six vertices, 36 triangles facing out.

const RINGS: usize = 3;
const SIDES: usize = 6;

/// The mesh as a binary STL. Vertex 0 is the bottom apex, then ring r's
/// side s is vertex 1 + 6 r + s, then the top apex. `moves` (three signed
/// bytes a vertex, /8 mm) move the first vertices, which are then scaled
/// by `scale`. Face i of side s is 6 s + k (k = 0, 1: the bottom and top
/// fans, 2-5: the bands); `keep` chooses the faces written.
pub fn closed_mesh_stl(moves: &[u8], scale: f32, keep: impl Fn(usize) -> bool) -> Vec<u8> {
    let mut v = vec![[0.0f32, 0.0, 0.0]];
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
    let f: Vec<[usize; 3]> = f
        .into_iter()
        .enumerate()
        .filter(|&(i, _)| keep(i))
        .map(|(_, t)| t)
        .collect();
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(f.len() as u32).to_le_bytes());
    for t in &f {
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
