//! Small planar geometry kit: points, robust orientation, segment crossing
//! with a consistent tie rule, intersection points that stay exact on
//! axis-parallel segments, ring area and point-in-rings.

/// A point in the plane, millimetres.
pub type Pt = [f64; 2];

/// Sign of the orientation of `c` relative to the directed line `a -> b`
/// (exact, via Shewchuk's adaptive predicates from the `robust` crate):
/// `true` when `c` is strictly left **or on the line**. Treating "on the line"
/// as "left" is the tie rule used everywhere: it is the same as perturbing a
/// point that lies exactly on a line by an infinitesimal amount to its left,
/// so crossing counts stay consistent (parity of crossings along an edge
/// equals the change of insideness).
#[inline]
pub fn left_or_on(a: Pt, b: Pt, c: Pt) -> bool {
    robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    ) >= 0.0
}

/// Do segments `p-q` and `c-d` cross (under the tie rule of [`left_or_on`])?
#[inline]
pub fn crosses(p: Pt, q: Pt, c: Pt, d: Pt) -> bool {
    left_or_on(c, d, p) != left_or_on(c, d, q) && left_or_on(p, q, c) != left_or_on(p, q, d)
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

/// Non-zero-winding point-in-region test over a set of oriented rings
/// (outer rings counter-clockwise, holes clockwise).
pub fn winding(rings: &[&[Pt]], p: Pt) -> i32 {
    let mut w = 0;
    for ring in rings {
        let n = ring.len();
        for i in 0..n {
            let a = ring[i];
            let b = ring[(i + 1) % n];
            if a[1] <= p[1] {
                if b[1] > p[1] && orient(a, b, p) > 0.0 {
                    w += 1;
                }
            } else if b[1] <= p[1] && orient(a, b, p) < 0.0 {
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
}
