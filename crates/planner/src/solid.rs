//! Solids and their horizontal sections.
//!
//! Built-in solids are sliced analytically: a cube's and a holed block's
//! section is computed from constants only (never from `z`), so it is the
//! bit-identical polygon on every layer; a sphere's section is a regular
//! polygon whose vertex `k` keeps its index (and so its identity) while its
//! radius changes. STL meshes are sliced by triangle-plane intersection with
//! the segments chained through the mesh edges they cross.
//!
//! Every ring vertex carries a *source id* (which mesh edge or which vertex
//! of the analytic outline produced it) and every ring edge a source id
//! (which face or which outline edge); these ids are what makes boundary
//! corners keep their identity from layer to layer.

use crate::geom::{ring_area, Pt};
use crate::PlanError;
use rustc_hash::FxHashMap as HashMap;

/// One closed contour of a section. Outer rings are counter-clockwise,
/// holes clockwise. Edge `k` goes from `pts[k]` to `pts[(k + 1) % n]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Ring {
    pub pts: Vec<Pt>,
    /// Source id of each vertex (stable across layers while the source lives).
    pub vertex_ids: Vec<u64>,
    /// Source id of each edge (unique within a section).
    pub edge_ids: Vec<u64>,
}

impl Ring {
    pub fn area(&self) -> f64 {
        ring_area(&self.pts)
    }
}

/// The section of a solid by the plane `z`.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    pub z: f64,
    pub rings: Vec<Ring>,
    /// Slice chains of a mesh that did not close (mesh not watertight),
    /// even across gaps up to the mesh's closing radius; they are dropped
    /// and counted here...
    pub open_chains: usize,
    /// ... and listed here: where each runs and the gap it would need.
    pub open_pieces: Vec<crate::closing::OpenPiece>,
    /// Gaps of open chains closed by a straight edge (see [`crate::closing`]),
    /// and the widest of them, mm.
    pub gaps_closed: usize,
    pub widest_gap: f64,
    /// Open pieces no longer than the closing radius dropped quietly
    /// ([`crate::closing::Closed::slivers`]).
    pub slivers: usize,
    /// Perimeter shells (thesis 4.7.3): inward offsets of the outline,
    /// printed as extra closed loops inside it (see [`add_shells`]).
    pub shells: Vec<Ring>,
}

/// Source-id space of shell vertices and edges (bit 62 set, so never equal
/// to an outline's ids).
const SHELL_TAG: u64 = 1 << 62;

/// Adds `count` shells `spacing` mm apart inside the outline (offsets by
/// `spacing, 2 spacing, ...`, computed by `i_overlay`'s outline offset with
/// bevel joins). A shell that vanishes (the section is too thin) is left
/// out. Shell vertex/edge `i` of contour `c` of shell `k` has source id
/// `SHELL_TAG | k << 40 | c << 20 | i`, so a prism's shells are the same on
/// every layer.
pub fn add_shells(sec: &mut Section, count: usize, spacing: f64) {
    use i_overlay::mesh::float::outline::offset::OutlineOffset;
    use i_overlay::mesh::float::style::OutlineStyle;
    sec.shells.clear();
    if sec.rings.is_empty() || count == 0 || !(spacing > 0.0 && spacing.is_finite()) {
        return;
    }
    let contours: Vec<Vec<Pt>> = sec.rings.iter().map(|r| r.pts.clone()).collect();
    for k in 1..=count.min(64) {
        let shapes = contours.outline_as::<i64>(&OutlineStyle::new(-(k as f64) * spacing));
        let mut c = 0u64;
        for shape in shapes {
            for contour in shape {
                if contour.len() < 3 {
                    continue;
                }
                let tag = SHELL_TAG | (k as u64) << 40 | (c & 0xF_FFFF) << 20;
                let n = contour.len() as u64;
                sec.shells.push(Ring {
                    vertex_ids: (0..n).map(|i| tag | (i & 0xF_FFFF)).collect(),
                    edge_ids: (0..n).map(|i| tag | (i & 0xF_FFFF)).collect(),
                    pts: contour,
                });
                c += 1;
            }
        }
    }
}

/// Which shell (1 = the outermost) `ring` of [`Section::shells`] is.
pub fn shell_number(ring: &Ring) -> Option<usize> {
    let id = *ring.vertex_ids.first()?;
    (id & SHELL_TAG != 0).then_some(((id & !SHELL_TAG) >> 40) as usize)
}

/// Axis-aligned 3D box `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bbox3 {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// Default number of segments of the polygon standing for a circle.
pub const CIRCLE_SEGMENTS: usize = 128;

/// A solid to be printed.
#[derive(Clone, Debug)]
pub enum Solid {
    /// `[0, size]^3`.
    Cube { size: f64 },
    /// Centre `(r, r, r)`, so its box is `[0, 2r]^3`; sections are regular
    /// `segments`-gons inscribed in the exact circle.
    Sphere { radius: f64, segments: usize },
    /// `[0, sx] x [0, sy] x [0, height]` with a vertical round hole of
    /// `hole_radius` through the middle (a `segments`-gon).
    HoledBlock {
        sx: f64,
        sy: f64,
        height: f64,
        hole_radius: f64,
        segments: usize,
    },
    /// A triangle mesh (from STL).
    Mesh(Mesh),
}

const TAG_OUTER: u64 = 0;
const TAG_HOLE: u64 = 1 << 32;

impl Solid {
    /// The thesis's cube (30 mm by default).
    pub fn cube(size: f64) -> Solid {
        Solid::Cube { size }
    }
    /// The thesis's sphere (radius 20 mm in the thesis).
    pub fn sphere(radius: f64) -> Solid {
        Solid::Sphere {
            radius,
            segments: CIRCLE_SEGMENTS,
        }
    }
    /// The thesis's "custom shape": a 2.5D block with a hole, 35 mm tall.
    /// The thesis gives no plan size; its grid cases (104 = 13 x 8 and
    /// 416 = 26 x 16 square cells) fix the aspect at 13:8, so gcz uses
    /// 65 x 40 mm (5 mm and 2.5 mm cells) with a 20 mm hole.
    pub fn holed_block() -> Solid {
        Solid::HoledBlock {
            sx: 65.0,
            sy: 40.0,
            height: 35.0,
            hole_radius: 10.0,
            segments: CIRCLE_SEGMENTS,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Solid::Cube { .. } => "cube",
            Solid::Sphere { .. } => "sphere",
            Solid::HoledBlock { .. } => "holed-block",
            Solid::Mesh(_) => "mesh",
        }
    }

    /// Whether every section is the same polygon (a prism).
    pub fn is_prism(&self) -> bool {
        matches!(self, Solid::Cube { .. } | Solid::HoledBlock { .. })
    }

    pub fn bbox(&self) -> Bbox3 {
        match self {
            Solid::Cube { size } => Bbox3 {
                min: [0.0; 3],
                max: [*size; 3],
            },
            Solid::Sphere { radius, .. } => Bbox3 {
                min: [0.0; 3],
                max: [2.0 * radius; 3],
            },
            Solid::HoledBlock { sx, sy, height, .. } => Bbox3 {
                min: [0.0; 3],
                max: [*sx, *sy, *height],
            },
            Solid::Mesh(m) => m.bbox,
        }
    }

    /// Sections at the given plane heights (any order).
    pub fn sections(&self, zs: &[f64]) -> Vec<Section> {
        match self {
            Solid::Mesh(m) => m.sections(zs),
            _ => zs.iter().map(|&z| self.analytic_section(z)).collect(),
        }
    }

    fn analytic_section(&self, z: f64) -> Section {
        let b = self.bbox();
        let mut rings = Vec::new();
        if z > b.min[2] && z < b.max[2] {
            match *self {
                Solid::Cube { size } => rings.push(rect_ring(size, size)),
                Solid::Sphere { radius, segments } => {
                    let d = z - radius;
                    let r2 = radius * radius - d * d;
                    if r2 > 0.0 {
                        rings.push(circle_ring(
                            [radius, radius],
                            r2.sqrt(),
                            segments.max(3),
                            false,
                        ));
                    }
                }
                Solid::HoledBlock {
                    sx,
                    sy,
                    hole_radius,
                    segments,
                    ..
                } => {
                    rings.push(rect_ring(sx, sy));
                    if hole_radius > 0.0 && 2.0 * hole_radius < sx.min(sy) {
                        rings.push(circle_ring(
                            [sx / 2.0, sy / 2.0],
                            hole_radius,
                            segments.max(3),
                            true,
                        ));
                    }
                }
                Solid::Mesh(_) => {}
            }
        }
        Section {
            z,
            rings,
            open_chains: 0,
            open_pieces: Vec::new(),
            gaps_closed: 0,
            widest_gap: 0.0,
            slivers: 0,
            shells: Vec::new(),
        }
    }
}

fn rect_ring(sx: f64, sy: f64) -> Ring {
    Ring {
        pts: vec![[0.0, 0.0], [sx, 0.0], [sx, sy], [0.0, sy]],
        vertex_ids: (0..4).map(|k| TAG_OUTER | k).collect(),
        edge_ids: (0..4).map(|k| TAG_OUTER | k).collect(),
    }
}

/// Regular polygon with vertices at angles `(k + 1/2) 2 pi / n`. The half
/// step keeps vertices off the axes through the centre, where grid lines of
/// an even grid lie. A hole is listed clockwise but vertex `k` keeps id `k`.
fn circle_ring(c: Pt, r: f64, n: usize, hole: bool) -> Ring {
    let tag = if hole { TAG_HOLE } else { TAG_OUTER };
    let mut idx: Vec<usize> = (0..n).collect();
    if hole {
        idx.reverse();
    }
    let pts = idx
        .iter()
        .map(|&k| {
            let a = (k as f64 + 0.5) * std::f64::consts::TAU / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect();
    let vertex_ids = idx.iter().map(|&k| tag | k as u64).collect();
    // Edge between vertex k and its successor on the circle, named by the
    // lower angle index (k, k+1 mod n) so it is the same edge either way.
    let edge_ids = (0..n)
        .map(|i| {
            let a = idx[i];
            let b = idx[(i + 1) % n];
            let lo = if (a + 1) % n == b { a } else { b };
            tag | lo as u64
        })
        .collect();
    Ring {
        pts,
        vertex_ids,
        edge_ids,
    }
}

/// An indexed triangle mesh in millimetres.
#[derive(Clone, Debug)]
pub struct Mesh {
    pub verts: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
    pub bbox: Bbox3,
    /// Open outline pieces are joined across gaps up to this many mm
    /// before the rest are dropped ([`crate::closing`]; default
    /// [`crate::closing::DEFAULT_CLOSING_RADIUS_MM`], 0 joins none).
    pub closing_radius: f64,
}

impl Mesh {
    /// Reads a binary or ASCII STL (via `stl_io`); vertices shared by
    /// triangles are merged by exact equality, as the file's float values are.
    pub fn from_stl_bytes(bytes: &[u8]) -> Result<Mesh, PlanError> {
        // Binary STL: refuse a header count that the size cannot hold
        // (stl_io would otherwise trust it).
        let ascii = bytes.len() >= 5
            && bytes[..5].eq_ignore_ascii_case(b"solid")
            && bytes.iter().take(1024).any(|&c| c == b'\n');
        if !ascii {
            if bytes.len() < 84 {
                return Err(PlanError::Stl(format!(
                    "{} bytes is too short for a binary STL (84-byte header needed)",
                    bytes.len()
                )));
            }
            let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
            let need = 84 + 50 * n;
            if (bytes.len() as u64) < need {
                return Err(PlanError::Stl(format!(
                    "binary STL header says {n} triangles ({need} bytes) but the file has {} bytes",
                    bytes.len()
                )));
            }
        }
        let mut cur = std::io::Cursor::new(bytes);
        let m = stl_io::read_stl(&mut cur).map_err(|e| PlanError::Stl(e.to_string()))?;
        let verts: Vec<[f64; 3]> = m
            .vertices
            .iter()
            .map(|v| [v.0[0] as f64, v.0[1] as f64, v.0[2] as f64])
            .collect();
        if verts.iter().flatten().any(|c| !c.is_finite()) {
            return Err(PlanError::Stl("a vertex coordinate is not finite".into()));
        }
        let mut faces = Vec::with_capacity(m.faces.len());
        for (i, f) in m.faces.iter().enumerate() {
            let [a, b, c] = f.vertices;
            if a >= verts.len() || b >= verts.len() || c >= verts.len() {
                return Err(PlanError::Stl(format!(
                    "triangle {i} has a bad vertex index"
                )));
            }
            if a == b || b == c || a == c {
                continue; // degenerate triangle: no area, no slice segment
            }
            faces.push([a as u32, b as u32, c as u32]);
        }
        if faces.is_empty() {
            return Err(PlanError::Stl("the mesh has no triangles".into()));
        }
        Ok(Mesh::new(verts, faces))
    }

    /// A mesh from vertices and faces (indices into `verts`; faces naming a
    /// vertex that does not exist are dropped).
    pub fn new(verts: Vec<[f64; 3]>, mut faces: Vec<[u32; 3]>) -> Mesh {
        faces.retain(|f| f.iter().all(|&i| (i as usize) < verts.len()));
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for v in &verts {
            for k in 0..3 {
                min[k] = min[k].min(v[k]);
                max[k] = max[k].max(v[k]);
            }
        }
        Mesh {
            verts,
            faces,
            bbox: Bbox3 { min, max },
            closing_radius: crate::closing::DEFAULT_CLOSING_RADIUS_MM,
        }
    }

    /// Moves the mesh so that its box starts at the origin (the print bed).
    pub fn to_origin(&mut self) {
        let m = self.bbox.min;
        for v in &mut self.verts {
            for k in 0..3 {
                v[k] -= m[k];
            }
        }
        for (k, mk) in m.iter().enumerate() {
            self.bbox.max[k] -= mk;
            self.bbox.min[k] = 0.0;
        }
    }

    /// Sections at many heights: faces are bucketed by the planes they span,
    /// so the cost is the number of (face, plane) crossings.
    pub fn sections(&self, zs: &[f64]) -> Vec<Section> {
        let mut order: Vec<usize> = (0..zs.len()).collect();
        order.sort_by(|&a, &b| zs[a].total_cmp(&zs[b]));
        let sorted: Vec<f64> = order.iter().map(|&i| zs[i]).collect();
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); zs.len()];
        for (fi, f) in self.faces.iter().enumerate() {
            let z = f.map(|v| self.verts[v as usize][2]);
            let lo = z[0].min(z[1]).min(z[2]);
            let hi = z[0].max(z[1]).max(z[2]);
            let start = sorted.partition_point(|&h| h < lo);
            let end = sorted.partition_point(|&h| h <= hi);
            for b in &mut buckets[start..end] {
                b.push(fi as u32);
            }
        }
        let mut out: Vec<Option<Section>> = vec![None; zs.len()];
        for (k, &i) in order.iter().enumerate() {
            out[i] = Some(self.section_of(zs[i], &buckets[k]));
        }
        out.into_iter().flatten().collect()
    }

    /// Section at one height from a set of candidate faces. A vertex with
    /// `z >= h` counts as above: this is the usual infinitesimal shift of the
    /// plane downwards, applied per vertex so that every face agrees and no
    /// segment degenerates to a point.
    fn section_of(&self, h: f64, faces: &[u32]) -> Section {
        // start edge key -> (end edge key, face, start point, end point)
        let mut next: HashMap<u64, (u64, u32, Pt, Pt)> =
            HashMap::with_capacity_and_hasher(faces.len(), Default::default());
        for &fi in faces {
            let f = self.faces[fi as usize];
            let v = f.map(|i| self.verts[i as usize]);
            let above = v.map(|p| p[2] >= h);
            if above[0] == above[1] && above[1] == above[2] {
                continue;
            }
            // Walking the triangle's boundary (counter-clockwise seen from
            // outside), the section segment runs from the edge going down
            // through the plane to the edge going up: solid on its left.
            let mut down: Option<(u64, Pt)> = None;
            let mut up: Option<(u64, Pt)> = None;
            for k in 0..3 {
                let (a, b) = (k, (k + 1) % 3);
                if above[a] != above[b] {
                    let (lo, hi) = if above[a] { (b, a) } else { (a, b) };
                    let (pl, ph) = (v[lo], v[hi]);
                    let t = (h - pl[2]) / (ph[2] - pl[2]);
                    let p = [pl[0] + t * (ph[0] - pl[0]), pl[1] + t * (ph[1] - pl[1])];
                    let (ia, ib) = (f[a].min(f[b]) as u64, f[a].max(f[b]) as u64);
                    let x = ((ia << 32) | ib, p);
                    if above[a] {
                        down = Some(x);
                    } else {
                        up = Some(x);
                    }
                }
            }
            let (Some(s), Some(e)) = (down, up) else {
                continue;
            };
            next.insert(s.0, (e.0, fi, s.1, e.1));
        }
        let mut rings = Vec::new();
        let mut pieces = Vec::new();
        let mut keys: Vec<u64> = next.keys().copied().collect();
        keys.sort_unstable();
        let mut used: HashMap<u64, bool> =
            HashMap::with_capacity_and_hasher(keys.len(), Default::default());
        // Open pieces first, from their heads (a start no segment ends
        // at), so that each is found whole; then the closed rings.
        let ends: rustc_hash::FxHashSet<u64> = next.values().map(|v| v.0).collect();
        let heads = keys.iter().filter(|k| !ends.contains(k));
        for &start in heads.chain(keys.iter()) {
            if used.contains_key(&start) {
                continue;
            }
            let mut piece = crate::closing::Piece {
                pts: Vec::new(),
                vertex_ids: Vec::new(),
                edge_ids: Vec::new(),
            };
            let mut cur = start;
            let mut last: Option<Pt> = None;
            let closed = loop {
                if used.insert(cur, true).is_some() {
                    break cur == start;
                }
                match next.get(&cur) {
                    Some(&(nk, face, p, q)) => {
                        piece.pts.push(p);
                        piece.vertex_ids.push(cur);
                        piece.edge_ids.push(face as u64);
                        last = Some(q);
                        cur = nk;
                    }
                    None => break false,
                }
            };
            if closed {
                let mut ring = Ring {
                    pts: piece.pts,
                    vertex_ids: piece.vertex_ids,
                    edge_ids: piece.edge_ids,
                };
                dedup_ring(&mut ring);
                if ring.pts.len() >= 3 {
                    rings.push(ring);
                }
            } else if let Some(q) = last {
                // the piece's end point, on the mesh edge `cur` where no
                // segment goes on
                piece.pts.push(q);
                piece.vertex_ids.push(cur);
                pieces.push(piece);
            }
        }
        let mut gaps_closed = 0;
        let mut slivers = 0;
        let mut widest_gap = 0.0f64;
        let mut open_pieces = Vec::new();
        if !pieces.is_empty() {
            let c = crate::closing::close_gaps(pieces, self.closing_radius);
            for mut r in c.rings {
                dedup_ring(&mut r);
                if r.pts.len() >= 3 {
                    rings.push(r);
                }
            }
            gaps_closed = c.gaps;
            widest_gap = c.widest;
            slivers = c.slivers;
            open_pieces = c.open;
        }
        // A mesh with inward normals gives reversed rings: fix by the sign
        // of the largest ring.
        if let Some(big) = rings
            .iter()
            .max_by(|a, b| a.area().abs().total_cmp(&b.area().abs()))
        {
            if big.area() < 0.0 {
                for r in &mut rings {
                    r.pts.reverse();
                    r.vertex_ids.reverse();
                    r.edge_ids.reverse();
                    r.edge_ids.rotate_left(1);
                }
            }
        }
        Section {
            z: h,
            rings,
            open_chains: open_pieces.len(),
            open_pieces,
            gaps_closed,
            widest_gap,
            slivers,
            shells: Vec::new(),
        }
    }
}

/// Drops zero-length edges (a plane through a mesh vertex makes two
/// crossing points coincide at that vertex).
fn dedup_ring(r: &mut Ring) {
    let n = r.pts.len();
    if n == 0 {
        return;
    }
    let keep: Vec<bool> = (0..n).map(|i| r.pts[i] != r.pts[(i + 1) % n]).collect();
    if keep.iter().all(|&k| k) {
        return;
    }
    let mut out = Ring {
        pts: Vec::new(),
        vertex_ids: Vec::new(),
        edge_ids: Vec::new(),
    };
    for (i, &k) in keep.iter().enumerate() {
        if k {
            out.pts.push(r.pts[i]);
            out.vertex_ids.push(r.vertex_ids[i]);
            out.edge_ids.push(r.edge_ids[i]);
        }
    }
    *r = out;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_sections_are_identical_and_exact() {
        let s = Solid::cube(30.0);
        let secs = s.sections(&[0.05, 10.05, 29.95]);
        assert_eq!(
            secs[0].rings[0].pts,
            vec![[0.0, 0.0], [30.0, 0.0], [30.0, 30.0], [0.0, 30.0]]
        );
        assert_eq!(secs[0].rings, secs[1].rings);
        assert_eq!(secs[1].rings, secs[2].rings);
        assert!(s.sections(&[30.5])[0].rings.is_empty());
    }

    #[test]
    fn holed_block_sections_are_identical() {
        let s = Solid::holed_block();
        let zs: Vec<f64> = (0..350).map(|k| (k as f64 + 0.5) * 0.1).collect();
        let secs = s.sections(&zs);
        assert_eq!(secs[0].rings.len(), 2);
        assert!(secs[0].rings[0].area() > 0.0 && secs[0].rings[1].area() < 0.0);
        let hole_area = -secs[0].rings[1].area();
        let exact = std::f64::consts::PI * 100.0;
        assert!((hole_area - exact).abs() / exact < 1e-3, "{hole_area}");
        for s in &secs[1..] {
            assert_eq!(s.rings, secs[0].rings);
        }
    }

    #[test]
    fn sphere_section_radius() {
        let s = Solid::sphere(20.0);
        let sec = &s.sections(&[20.0 + 12.0])[0];
        let r = sec.rings[0]
            .pts
            .iter()
            .map(|p| crate::geom::dist(*p, [20.0, 20.0]));
        for d in r {
            assert!((d - 16.0).abs() < 1e-9);
        }
        // vertex ids are the same on another layer
        let other = &s.sections(&[3.0])[0];
        assert_eq!(other.rings[0].vertex_ids, sec.rings[0].vertex_ids);
        assert_eq!(other.rings[0].edge_ids, sec.rings[0].edge_ids);
    }

    fn tetra_box(z0: f64, z1: f64) -> Mesh {
        // unit box as 12 triangles, outward normals
        let v = vec![
            [0.0, 0.0, z0],
            [1.0, 0.0, z0],
            [1.0, 1.0, z0],
            [0.0, 1.0, z0],
            [0.0, 0.0, z1],
            [1.0, 0.0, z1],
            [1.0, 1.0, z1],
            [0.0, 1.0, z1],
        ];
        let f = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        Mesh::new(v, f)
    }

    #[test]
    fn mesh_box_slices_to_one_ccw_square() {
        let m = tetra_box(0.0, 2.0);
        let secs = m.sections(&[0.5, 1.0, 2.5]);
        assert_eq!(secs[0].rings.len(), 1);
        assert!((secs[0].rings[0].area() - 1.0).abs() < 1e-12);
        assert_eq!(secs[0].open_chains, 0);
        assert!(secs[2].rings.is_empty());
        // plane through no vertex and one through none: same outline
        assert!((secs[1].rings[0].area() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn plane_through_vertices_is_shifted() {
        let m = tetra_box(0.0, 2.0);
        let s = &m.sections(&[2.0])[0];
        // z = 2 counts as above: the top vertices are on the plane and the
        // section is the full square (just below the top), with no
        // zero-length edge.
        assert_eq!(s.rings.len(), 1);
        let r = &s.rings[0];
        assert!((r.area() - 1.0).abs() < 1e-12);
        for i in 0..r.pts.len() {
            assert!(crate::geom::dist(r.pts[i], r.pts[(i + 1) % r.pts.len()]) > 0.0);
        }
    }

    #[test]
    fn shells_are_inset_and_stable() {
        let s = Solid::holed_block();
        let mut a = s.sections(&[1.0])[0].clone();
        let mut b = s.sections(&[30.0])[0].clone();
        add_shells(&mut a, 2, 0.5);
        add_shells(&mut b, 2, 0.5);
        assert_eq!(a.shells, b.shells);
        // two shells, each an outer rectangle and a hole
        assert_eq!(a.shells.len(), 4);
        let outer: Vec<&Ring> = a.shells.iter().filter(|r| r.area() > 0.0).collect();
        assert_eq!(outer.len(), 2);
        let areas: Vec<f64> = outer.iter().map(|r| r.area()).collect();
        assert!(
            areas.contains(&(64.0 * 39.0)) && areas.contains(&(63.0 * 38.0)),
            "{areas:?}"
        );
        // a thin section loses the shells that do not fit
        let mut c = Solid::cube(0.8).sections(&[0.4])[0].clone();
        add_shells(&mut c, 2, 0.5);
        assert!(c.shells.is_empty());
    }

    #[test]
    fn stl_errors_are_reported() {
        assert!(Mesh::from_stl_bytes(b"").is_err());
        let mut b = vec![0u8; 84];
        b[80] = 0xff;
        b[81] = 0xff;
        assert!(Mesh::from_stl_bytes(&b).is_err());
        assert!(
            Mesh::from_stl_bytes(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 1 2\n").is_err()
        );
    }
}
