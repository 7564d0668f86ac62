//! Node numbering: how a layer's visited points become node numbers.
//!
//! The rule (used by the G-code converter, and by the G-code writer to know
//! when it must leave a numbering hint):
//! 1. a coordinate recurring within a layer keeps one number;
//! 2. a coordinate that was in the previous layer keeps its number from
//!    there (so unchanged geometry gives a 2.5D line, and numbers of vanished
//!    coordinates become `x`);
//! 3. new coordinates take the lowest numbers not yet used in this layer, in
//!    order of first appearance.
//!
//! Coordinates are compared by value (`10` and `10.0` are one point); the
//! node keeps the text of its first appearance in the layer.

use crate::format::{Geometry, Point, Step};
use std::hash::{BuildHasherDefault, Hasher};

/// A fast hasher for [`Key`]s (the std SipHash was a tenth of the
/// conversion time). Multiplicative mixing as in rustc's FxHash; the keys
/// come from the user's own files, so hash flooding is not a concern.
#[derive(Default)]
pub(crate) struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

pub(crate) type HashMap<K, V> = std::collections::HashMap<K, V, BuildHasherDefault<KeyHasher>>;

/// A coordinate's identity: the bits of its x and y values (with -0 = +0).
pub(crate) type Key = (u64, u64);

pub(crate) fn key(p: &Point) -> Key {
    let b = |v: f64| if v == 0.0 { 0u64 } else { v.to_bits() };
    (b(p.x.value()), b(p.y.value()))
}

/// Numbers a layer given as segments of points (each segment at least two
/// points; consecutive points distinct), with the previous layer's table.
pub(crate) fn number_layer(segments: &[Vec<Point>], prev: &[Option<Point>]) -> Geometry {
    let mut prev_map: HashMap<Key, u32> =
        HashMap::with_capacity_and_hasher(prev.len(), Default::default());
    for (i, p) in prev.iter().enumerate() {
        if let Some(p) = p {
            prev_map.entry(key(p)).or_insert(i as u32);
        }
    }
    // Distinct points in order of first appearance.
    let mut index: HashMap<Key, usize> = HashMap::default();
    let mut distinct: Vec<&Point> = Vec::new();
    for p in segments.iter().flatten() {
        index.entry(key(p)).or_insert_with(|| {
            distinct.push(p);
            distinct.len() - 1
        });
    }
    let mut number: Vec<Option<u32>> = distinct
        .iter()
        .map(|p| prev_map.get(&key(p)).copied())
        .collect();
    let mut used: Vec<bool> = Vec::new();
    for n in number.iter().flatten() {
        let n = *n as usize;
        if used.len() <= n {
            used.resize(n + 1, false);
        }
        used[n] = true;
    }
    let mut next = 0usize;
    for slot in number.iter_mut().filter(|s| s.is_none()) {
        while next < used.len() && used[next] {
            next += 1;
        }
        *slot = Some(next as u32);
        next += 1;
    }
    let len = number
        .iter()
        .flatten()
        .map(|&n| n as usize + 1)
        .max()
        .unwrap_or(0);
    let mut nodes: Vec<Option<Point>> = vec![None; len];
    for (p, n) in distinct.iter().zip(&number) {
        if let Some(n) = n {
            nodes[*n as usize] = Some((*p).clone());
        }
    }
    let mut path = Vec::with_capacity(segments.iter().map(|s| s.len() + 1).sum());
    for seg in segments {
        if !path.is_empty() {
            path.push(Step::Travel);
        }
        for p in seg {
            let n = number[index[&key(p)]].unwrap_or(0);
            path.push(Step::Node(n));
        }
    }
    Geometry { path, nodes }
}

/// Applies a numbering hint (a paths.txt line) to a layer's segments: the
/// hint must have the same shape (same segment lengths) and give each
/// number one coordinate. Numbers above `cap` are refused (bounded memory).
/// `None` when the hint does not fit.
pub(crate) fn apply_hint(segments: &[Vec<Point>], hint: &[Step], cap: usize) -> Option<Geometry> {
    let hint_segs: Vec<&[Step]> = hint.split(|s| *s == Step::Travel).collect();
    if hint_segs.len() != segments.len() || hint.is_empty() && !segments.is_empty() {
        return None;
    }
    let mut nodes: Vec<Option<Point>> = Vec::new();
    for (hs, seg) in hint_segs.iter().zip(segments) {
        if hs.len() != seg.len() {
            return None;
        }
        for (s, p) in hs.iter().zip(seg) {
            let Step::Node(n) = *s else { return None };
            let n = n as usize;
            if n > cap {
                return None;
            }
            if nodes.len() <= n {
                nodes.resize(n + 1, None);
            }
            match &nodes[n] {
                None => nodes[n] = Some(p.clone()),
                Some(q) if key(q) == key(p) => {}
                Some(_) => return None,
            }
        }
    }
    Some(Geometry {
        path: hint.to_vec(),
        nodes,
    })
}

/// The segments of a geometry as points (for the writer's hint decision).
pub(crate) fn segments_of(g: &Geometry) -> Vec<Vec<Point>> {
    g.segments()
        .map(|s| {
            s.iter()
                .filter_map(|st| match st {
                    Step::Node(n) => g.node(*n).cloned(),
                    Step::Travel => None,
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: &str, y: &str) -> Point {
        Point::parse(x, y).unwrap()
    }

    #[test]
    fn canonical_numbering() {
        let a = p("0", "0");
        let b = p("1", "0");
        let c = p("1", "1");
        let g = number_layer(&[vec![a.clone(), b.clone(), c.clone(), a.clone()]], &[]);
        assert_eq!(
            g.path,
            vec![Step::Node(0), Step::Node(1), Step::Node(2), Step::Node(0)]
        );
        assert_eq!(
            g.nodes,
            vec![Some(a.clone()), Some(b.clone()), Some(c.clone())]
        );
        // Next layer: b vanishes, c stays, d is new and takes the lowest free
        // number (1, b's), a is written "0.0" but is the same value.
        let d = p("5", "5");
        let a2 = p("0.0", "0");
        let g2 = number_layer(&[vec![c.clone(), d.clone(), a2.clone()]], &g.nodes);
        assert_eq!(g2.path, vec![Step::Node(2), Step::Node(1), Step::Node(0)]);
        assert_eq!(g2.nodes, vec![Some(a2), Some(d), Some(c.clone())]);
        // Only c: numbers 0 and 1 become x.
        let g3 = number_layer(&[vec![c.clone(), p("9", "9")]], &g.nodes);
        assert_eq!(g3.path, vec![Step::Node(2), Step::Node(0)]);
        assert_eq!(g3.nodes[1], None);
    }

    #[test]
    fn hints() {
        let a = p("0", "0");
        let b = p("1", "0");
        let segs = vec![vec![a.clone(), b.clone(), a.clone()]];
        let hint = [Step::Node(3), Step::Node(2), Step::Node(3)];
        let g = apply_hint(&segs, &hint, 10).unwrap();
        assert_eq!(g.nodes, vec![None, None, Some(b.clone()), Some(a.clone())]);
        // Wrong shape, inconsistent, too large.
        assert!(apply_hint(&segs, &hint[..2], 10).is_none());
        // Two numbers for one point are fine; one number for two points is not.
        assert!(apply_hint(&segs, &[Step::Node(3), Step::Node(2), Step::Node(4)], 10).is_some());
        assert!(apply_hint(&segs, &[Step::Node(3), Step::Node(2), Step::Node(2)], 10).is_none());
        assert!(apply_hint(&segs, &[Step::Node(3), Step::Node(3), Step::Node(3)], 10).is_none());
        assert!(apply_hint(&segs, &hint, 2).is_none());
    }
}
