//! Cells of a graph drawing: the faces of the rotation system given by the
//! node positions (neighbours sorted counter-clockwise). For a planar
//! straight-line drawing, such as a layer's Voronoi section, these are the
//! Voronoi cells plus the outer boundary (and one face per hole), i.e. the
//! thesis's "list of Voronoi cells, including boundary as a cell". Every
//! directed edge (dart) lies on exactly one face, so tracing every face once
//! traverses every edge exactly twice, once in each direction (the
//! argument of the thesis's Figure 3.2). For a non-planar drawing the faces
//! are those of the embedding on some surface the rotation system defines;
//! the same property holds.

use crate::graph::Graph;
use std::sync::OnceLock;

/// The faces, as cyclic sequences of darts. A dart is an adjacency entry
/// index of [`Graph`] (entry `k` of node `u` pointing to `w` is the dart
/// u->w).
#[derive(Debug)]
pub(crate) struct Faces {
    /// Face of each dart.
    pub dart_face: Vec<u32>,
    /// Source node of each dart.
    pub dart_src: Vec<u32>,
    /// Face `f` is `seq[start[f]..start[f + 1]]` (darts in traversal order).
    pub start: Vec<u32>,
    pub seq: Vec<u32>,
    /// Key of each face (see [`face_keys`]), computed when first asked for.
    keys: OnceLock<Vec<u64>>,
    /// The keys as an open-addressing set (power-of-two table, 0 = empty;
    /// a key 0 is stored as 1, which can only merge two keys' identities
    /// with the same 2^-64 odds as any hash collision).
    set: OnceLock<Vec<u64>>,
}

impl Faces {
    #[cfg(test)]
    pub fn count(&self) -> usize {
        self.start.len() - 1
    }
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }
    /// The face's nodes, closed (first == last).
    pub fn nodes(&self, f: u32) -> impl Iterator<Item = u32> + '_ {
        let d = self.darts(f);
        d.iter()
            .chain(d.first())
            .map(move |&k| self.dart_src[k as usize])
    }
    pub fn darts(&self, f: u32) -> &[u32] {
        &self.seq[self.start[f as usize] as usize..self.start[f as usize + 1] as usize]
    }
}

/// The dart that follows `k` (u->w) on its face: at w, the neighbour just
/// clockwise of u, which keeps the face on the left.
#[inline]
pub(crate) fn next_dart(g: &Graph, k: u32) -> u32 {
    let t = g.twin[k as usize];
    let w = g.adj[k as usize].0 as usize;
    let s = g.adj_start[w];
    let d = g.adj_start[w + 1] - s;
    let i = t - s;
    if i == 0 {
        s + d - 1
    } else {
        s + i - 1
    }
}

pub(crate) fn faces(g: &Graph) -> &Faces {
    g.faces.get_or_init(|| compute(g))
}

fn compute(g: &Graph) -> Faces {
    let nd = g.adj.len();
    let mut dart_src = vec![0u32; nd];
    for v in 0..g.node_count() {
        for k in g.adj_start[v]..g.adj_start[v + 1] {
            dart_src[k as usize] = v as u32;
        }
    }
    let mut dart_face = vec![u32::MAX; nd];
    let mut start = vec![0u32];
    let mut seq = Vec::with_capacity(nd);
    for k0 in 0..nd as u32 {
        if dart_face[k0 as usize] != u32::MAX {
            continue;
        }
        let f = (start.len() - 1) as u32;
        let mut k = k0;
        loop {
            dart_face[k as usize] = f;
            seq.push(k);
            k = next_dart(g, k);
            if k == k0 {
                break;
            }
        }
        start.push(seq.len() as u32);
    }
    Faces {
        dart_face,
        dart_src,
        start,
        seq,
        keys: OnceLock::new(),
        set: OnceLock::new(),
    }
}

/// A key per face of `g`: a hash of its cyclic sequence of node ids
/// (counter-clockwise), rotated to the lexicographically least rotation, so
/// the same cell has the same key in another layer's graph whatever the
/// internal numbering. (Equal keys of different cells would need a 64-bit
/// hash collision; even then the updater stays correct, as it re-checks
/// every reused step against the next graph.)
pub(crate) fn face_keys(g: &Graph) -> &[u64] {
    let fs = faces(g);
    fs.keys.get_or_init(|| {
        let mut buf: Vec<u32> = Vec::new();
        (0..fs.len() as u32)
            .map(|f| {
                buf.clear();
                buf.extend(
                    fs.darts(f)
                        .iter()
                        .map(|&k| g.ids[fs.dart_src[k as usize] as usize]),
                );
                cyclic_key(&buf)
            })
            .collect()
    })
}

/// Whether `g` has a face with key `k` (see [`face_keys`]).
pub(crate) fn has_face_key(g: &Graph, k: u64) -> bool {
    let fs = faces(g);
    let set = fs.set.get_or_init(|| {
        let keys = face_keys(g);
        let cap = (2 * keys.len()).next_power_of_two().max(16);
        let mut t = vec![0u64; cap];
        for &k in keys {
            let k = k.max(1);
            let mut i = (k as usize) & (cap - 1);
            while t[i] != 0 && t[i] != k {
                i = (i + 1) & (cap - 1);
            }
            t[i] = k;
        }
        t
    });
    let k = k.max(1);
    let mask = set.len() - 1;
    let mut i = (k as usize) & mask;
    loop {
        match set[i] {
            0 => return false,
            x if x == k => return true,
            _ => i = (i + 1) & mask,
        }
    }
}

fn cyclic_key(ids: &[u32]) -> u64 {
    let n = ids.len();
    let min = ids.iter().copied().min().unwrap_or(0);
    let mut best = usize::MAX;
    for i in 0..n {
        if ids[i] != min {
            continue;
        }
        if best == usize::MAX {
            best = i;
            continue;
        }
        for j in 1..n {
            let (a, b) = (ids[(i + j) % n], ids[(best + j) % n]);
            if a != b {
                if a < b {
                    best = i;
                }
                break;
            }
        }
    }
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ n as u64;
    let (tail, head) = ids.split_at(best.min(n));
    for &x in head.iter().chain(tail) {
        h = (h ^ x as u64)
            .wrapping_mul(0x0000_0100_0000_01b3)
            .rotate_left(23);
    }
    h ^ (h >> 29)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::Point;
    use crate::test_graphs::grid;

    #[test]
    fn cyclic_keys_ignore_rotation_only() {
        assert_eq!(cyclic_key(&[3, 1, 2]), cyclic_key(&[1, 2, 3]));
        assert_eq!(cyclic_key(&[2, 3, 1]), cyclic_key(&[1, 2, 3]));
        assert_ne!(cyclic_key(&[1, 3, 2]), cyclic_key(&[1, 2, 3]));
        assert_ne!(cyclic_key(&[1, 2, 3, 4]), cyclic_key(&[1, 2, 3]));
        // repeated least id: 1,5,1,4 vs its rotation 1,4,1,5
        assert_eq!(cyclic_key(&[1, 5, 1, 4]), cyclic_key(&[1, 4, 1, 5]));
        assert_ne!(cyclic_key(&[1, 5, 1, 4]), cyclic_key(&[1, 5, 4, 1]));
    }

    #[test]
    fn square_with_diagonal_has_three_faces() {
        // 0(0,0) 1(1,0) 2(1,1) 3(0,1), diagonal 0-2
        let g = Graph::new(
            [
                (0, Point::new(0.0, 0.0)),
                (1, Point::new(1.0, 0.0)),
                (2, Point::new(1.0, 1.0)),
                (3, Point::new(0.0, 1.0)),
            ],
            [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)],
        )
        .unwrap();
        let f = faces(&g);
        assert_eq!(f.count(), 3);
        let mut sizes: Vec<usize> = (0..3).map(|i| f.darts(i).len()).collect();
        sizes.sort();
        assert_eq!(sizes, vec![3, 3, 4]);
    }

    #[test]
    fn grid_faces_are_cells_plus_boundary() {
        let g = grid(4); // 4x4 cells
        let f = faces(&g);
        assert_eq!(f.count(), 16 + 1);
        assert_eq!(f.seq.len(), 2 * g.edge_count());
    }

    #[test]
    fn a_spur_is_walked_out_and_back_inside_its_face() {
        // triangle 0,1,2 with a spur 2-3
        let g = Graph::new(
            [
                (0, Point::new(0.0, 0.0)),
                (1, Point::new(2.0, 0.0)),
                (2, Point::new(1.0, 1.0)),
                (3, Point::new(1.0, 3.0)),
            ],
            [(0, 1), (1, 2), (2, 0), (2, 3)],
        )
        .unwrap();
        let f = faces(&g);
        assert_eq!(f.count(), 2);
        let mut sizes: Vec<usize> = (0..2).map(|i| f.darts(i).len()).collect();
        sizes.sort();
        assert_eq!(sizes, vec![3, 5]);
    }
}
