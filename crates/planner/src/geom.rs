//! Small planar geometry kit: points, robust orientation, segment crossing
//! with a consistent tie rule (the section moved by an infinitesimal
//! translation against the cell diagram), intersection points that stay exact on
//! axis-parallel segments, ring area and point-in-rings.

/// A point in the plane, millimetres.
pub type Pt = [f64; 2];

/// Whether `c` is left of or on the directed line `a -> b` (exact, via
/// Shewchuk's adaptive predicates from the `robust` crate).
#[inline]
pub fn left_or_on(a: Pt, b: Pt, c: Pt) -> bool {
    robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    ) >= 0.0
}

/// The tie rule between the two sets of segments a layer is built from
/// (cell-diagram edges and section segments): the section is taken as
/// moved by an infinitesimal translation `(e, e^2)` (`e -> 0+`) against
/// the diagram. That is one motion of every section point at once, so the
/// moved section is a closed set of rings like the real one and crossing
/// parities along diagram edges stay those of its winding ([`winding`]
/// uses the same motion), and it is generic: no section point then lies
/// on a diagram line and no diagram point on a section line. (Testing
/// "on the line counts as left" per predicate is not one motion: a
/// diagram vertex exactly at a section vertex could then be outside for
/// one of its edges and inside for another.)
///
/// Whether diagram point `x` is strictly left of the moved section line
/// `a -> b`. False when `a == b`.
#[inline]
pub fn diagram_point_left(a: Pt, b: Pt, x: Pt) -> bool {
    // orient(a + t, b + t, x) = orient(a, b, x) + (b.y - a.y) e - (b.x - a.x) e^2
    let o = orient(a, b, x);
    if o != 0.0 {
        return o > 0.0;
    }
    if b[1] != a[1] {
        return b[1] > a[1];
    }
    a[0] > b[0]
}

/// Whether the moved section point `c` is strictly left of the diagram
/// line `p -> q` (see [`diagram_point_left`]). False when `p == q`.
#[inline]
pub fn section_point_left(p: Pt, q: Pt, c: Pt) -> bool {
    // orient(p, q, c + t) = orient(p, q, c) - (q.y - p.y) e + (q.x - p.x) e^2
    let o = orient(p, q, c);
    if o != 0.0 {
        return o > 0.0;
    }
    if q[1] != p[1] {
        return q[1] < p[1];
    }
    q[0] > p[0]
}

/// Does diagram segment `p-q` cross section segment `c-d` (the section
/// moved as [`diagram_point_left`] says)? A zero-length segment crosses
/// nothing.
#[inline]
pub fn crosses(p: Pt, q: Pt, c: Pt, d: Pt) -> bool {
    diagram_point_left(c, d, p) != diagram_point_left(c, d, q)
        && section_point_left(p, q, c) != section_point_left(p, q, d)
}

/// Intersection of the lines through `p-q` and `c-d`, returned with the
/// parameters along both segments. Coordinates of an axis-parallel segment
/// are copied exactly (a crossing on `x = 7.5` has `x == 7.5`), so a grid
/// line meeting a box side gives the same bits on every layer and the same
/// value as the grid node.
pub fn intersect(p: Pt, q: Pt, c: Pt, d: Pt) -> (Pt, f64, f64) {
    let r = [q[0] - p[0], q[1] - p[1]];
    let s = [d[0] - c[0], d[1] - c[1]];
    let den = r[0] * s[1] - r[1] * s[0];
    let w = [c[0] - p[0], c[1] - p[1]];
    let (t, u) = if den == 0.0 {
        (0.5, 0.5)
    } else {
        (
            (w[0] * s[1] - w[1] * s[0]) / den,
            (w[0] * r[1] - w[1] * r[0]) / den,
        )
    };
    let t = t.clamp(0.0, 1.0);
    let u = u.clamp(0.0, 1.0);
    let mut x = c[0] + u * s[0];
    let mut y = c[1] + u * s[1];
    if p[0] == q[0] {
        x = p[0];
    } else if c[0] == d[0] {
        x = c[0];
    }
    if p[1] == q[1] {
        y = p[1];
    } else if c[1] == d[1] {
        y = c[1];
    }
    ([x, y], t, u)
}

/// Signed area of a closed ring (positive = counter-clockwise).
pub fn ring_area(pts: &[Pt]) -> f64 {
    let n = pts.len();
    let mut a = 0.0;
    for i in 0..n {
        let p = pts[i];
        let q = pts[(i + 1) % n];
        a += p[0] * q[1] - q[0] * p[1];
    }
    a * 0.5
}

/// Non-zero-winding point-in-region test of a diagram point over a set of
/// oriented section rings (outer rings counter-clockwise, holes
/// clockwise), the rings moved as [`diagram_point_left`] says: so a point
/// on a ring is inside or outside as the crossings along diagram edges
/// count it, never both.
pub fn winding(rings: &[&[Pt]], p: Pt) -> i32 {
    // the moved ring's vertex a is below p's horizontal iff a.y < p.y
    let mut w = 0;
    for ring in rings {
        let n = ring.len();
        for i in 0..n {
            let a = ring[i];
            let b = ring[(i + 1) % n];
            if a[1] < p[1] {
                if b[1] >= p[1] && diagram_point_left(a, b, p) {
                    w += 1;
                }
            } else if b[1] < p[1] && !diagram_point_left(a, b, p) {
                w -= 1;
            }
        }
    }
    w
}

/// Exact orientation value (positive = `c` left of `a -> b`).
#[inline]
pub fn orient(a: Pt, b: Pt, c: Pt) -> f64 {
    robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    )
}

/// Euclidean distance.
#[inline]
pub fn dist(a: Pt, b: Pt) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_and_exact_axis_intersection() {
        let (p, _, _) = intersect([7.5, -1.0], [7.5, 3.0], [0.0, 0.0], [30.0, 0.0]);
        assert_eq!(p, [7.5, 0.0]);
        assert!(crosses([7.5, -1.0], [7.5, 3.0], [0.0, 0.0], [30.0, 0.0]));
        assert!(!crosses([7.5, 1.0], [7.5, 3.0], [0.0, 0.0], [30.0, 0.0]));
    }

    #[test]
    fn tie_rule_counts_a_touch_twice_or_never() {
        // Ring vertex (5,0) exactly on the segment y = 0: the ring passes
        // through (transversal) -> exactly one crossing; touches -> 0 or 2.
        let seg = ([0.0, 0.0], [10.0, 0.0]);
        let through = [([5.0, -1.0], [5.0, 0.0]), ([5.0, 0.0], [6.0, 1.0])];
        let n = through
            .iter()
            .filter(|(c, d)| crosses(seg.0, seg.1, *c, *d))
            .count();
        assert_eq!(n, 1);
        let touch = [([4.0, -1.0], [5.0, 0.0]), ([5.0, 0.0], [6.0, -1.0])];
        let n = touch
            .iter()
            .filter(|(c, d)| crosses(seg.0, seg.1, *c, *d))
            .count();
        assert_eq!(n % 2, 0);
    }

    #[test]
    fn winding_square_with_hole() {
        let outer = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let hole = [[4.0, 4.0], [4.0, 6.0], [6.0, 6.0], [6.0, 4.0]];
        let rings: [&[Pt]; 2] = [&outer, &hole];
        assert_eq!(winding(&rings, [1.0, 1.0]), 1);
        assert_eq!(winding(&rings, [5.0, 5.0]), 0);
        assert_eq!(winding(&rings, [11.0, 5.0]), 0);
        assert!(ring_area(&outer) > 0.0 && ring_area(&hole) < 0.0);
    }

    /// Crossings of `p-q` with the rings.
    fn crossings(rings: &[&[Pt]], p: Pt, q: Pt) -> i32 {
        let mut n = 0;
        for r in rings {
            for i in 0..r.len() {
                n += i32::from(crosses(p, q, r[i], r[(i + 1) % r.len()]));
            }
        }
        n
    }

    #[test]
    fn a_diagram_vertex_on_a_ring_vertex_is_inside_or_outside_for_all_its_edges() {
        // the stl_plan fuzz crash, in small numbers: a grid node exactly
        // at a convex vertex of a hexagon-like ring, edges to four sides
        let ring = [
            [0.0, 2.0],
            [1.0, 0.0],
            [3.0, 0.0],
            [4.0, 2.0],
            [3.0, 4.0],
            [1.0, 4.0],
        ];
        let rings: [&[Pt]; 1] = [&ring];
        for v in ring.iter().copied().chain([[2.0, 0.0], [2.0, 2.0]]) {
            let wv = winding(&rings, v);
            for far in [
                [-9.0, v[1]],
                [9.0, v[1]],
                [v[0], -9.0],
                [v[0], 9.0],
                [-9.0, -9.0],
            ] {
                assert_eq!(winding(&rings, far), 0);
                assert_eq!(
                    crossings(&rings, v, far) % 2,
                    wv.rem_euclid(2),
                    "{v:?} -> {far:?}"
                );
                assert_eq!(
                    crossings(&rings, far, v) % 2,
                    wv.rem_euclid(2),
                    "{far:?} -> {v:?}"
                );
            }
        }
    }

    proptest::proptest! {
        /// On a tiny integer lattice (so that points on lines, shared
        /// points and collinear overlaps are everywhere), the crossings of
        /// any segment with any closed rings change the winding's parity
        /// as they must: the tie rule is one motion of the rings.
        #[test]
        fn crossing_parity_is_the_winding_change(
            rings in proptest::collection::vec(
                proptest::collection::vec((0i32..5, 0i32..5), 1..7), 1..3),
            p in (0i32..5, 0i32..5),
            q in (0i32..5, 0i32..5),
        ) {
            let rings: Vec<Vec<Pt>> = rings
                .iter()
                .map(|r| r.iter().map(|&(x, y)| [f64::from(x), f64::from(y)]).collect())
                .collect();
            let refs: Vec<&[Pt]> = rings.iter().map(|r| r.as_slice()).collect();
            let (p, q) = ([f64::from(p.0), f64::from(p.1)], [f64::from(q.0), f64::from(q.1)]);
            let change = (winding(&refs, p) - winding(&refs, q)).rem_euclid(2);
            proptest::prop_assert_eq!(crossings(&refs, p, q) % 2, change);
        }
    }
}
