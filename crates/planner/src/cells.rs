//! Cell patterns and their planar sections.
//!
//! # The section of a 3D Voronoi diagram is a power diagram
//!
//! For sites `s_i = (x_i, y_i, z_i)` and a point `p = (x, y)` of the plane
//! `z = h`, the squared 3D distance is `|p - (x_i, y_i)|^2 + (h - z_i)^2`: the
//! power distance of `p` to the planar site `(x_i, y_i)` with weight
//! `-(h - z_i)^2`. So the section of the 3D Voronoi diagram at `z = h` is the
//! 2D power diagram of the projected sites, and no 3D diagram is built.
//!
//! Each cell is computed on its own: a box (the solid's box grown by a
//! margin) is clipped by the half-planes `pow_i(p) <= pow_j(p)` of the other
//! sites, taken in order of increasing 3D distance `D_ij = |s_i - s_j|`.
//!
//! # Security radius with weights
//!
//! Let `R` be the largest 3D distance from `s_i` to a vertex of the current
//! (convex) cell lifted to `z = h`; every point `P` of the cell has
//! `|P - s_i| <= R`. A site `j` can cut the cell only at a point `P` with
//! `|P - s_j| < |P - s_i|`, and the triangle inequality gives
//! `|P - s_j| >= D_ij - |P - s_i|`, hence `D_ij < 2 |P - s_i| <= 2 R`.
//! So once the next site has `D_ij >= 2R`, no later site can cut the cell.
//! The usual 2D bound `d_ij >= 2r` becomes this bound on the 3D distances
//! (the planar distance alone is not enough: a site far below the plane
//! with a close projection has a large weight and may not cut at all, and
//! one with a farther projection but close to the plane may). The sort order
//! `D_ij` does not depend on `h`, so it is computed once for the print.
//!
//! # Identities
//!
//! A diagram vertex is named by the set of cells meeting there (and box
//! sides for vertices on the box), a [`VKey`]; its coordinates are computed
//! from that key alone, so every cell that has the vertex gets the same bits.

use crate::geom::Pt;
use crate::PlanError;

/// Sorted ids of the cells (and box sides) meeting at a diagram vertex,
/// padded with [`PAD`].
pub type VKey = [u32; 4];
/// Padding of a [`VKey`].
pub const PAD: u32 = u32::MAX;
/// Box side labels: bottom, right, top, left (counter-clockwise).
pub const SIDE0: u32 = u32::MAX - 8;

/// Is this label a box side (not a cell)?
#[inline]
pub fn is_side(l: u32) -> bool {
    (SIDE0..SIDE0 + 4).contains(&l)
}

/// How the space is divided into cells.
#[derive(Clone, Debug, PartialEq)]
pub enum CellSpec {
    /// `count` random 3D sites in the solid's box (seeded, deterministic).
    Random { count: usize, seed: u64 },
    /// `nx x ny` vertical square prisms over the solid's box.
    Grid { nx: usize, ny: usize },
    /// Two patterns side by side (thesis Figure 2.3): `left` over the half
    /// of the box with `x` below the middle, `right` over the other half,
    /// each laid out over its half as if it were the whole box.
    Composite {
        left: Box<CellSpec>,
        right: Box<CellSpec>,
    },
}

impl CellSpec {
    /// Parses `random:N`, `grid:AxB`, `grid:N` or `composite:P,Q` (P in
    /// the left half, Q in the right; P and Q are random or grid). `seed` is
    /// used by random (the right half of a composite uses `seed + 1`).
    ///
    /// `grid:AxB` is A columns (along X) by B rows (along Y). `grid:N` is
    /// about N cells in the shape of the box the cells are laid over:
    /// `size` is that box's X and Y extent, mm (a composite's halves are
    /// each half as wide); see [`grid_about`] for the rule.
    pub fn parse(s: &str, seed: u64, size: [f64; 2]) -> Result<CellSpec, PlanError> {
        let bad = |m: &str| PlanError::Cells(format!("`{s}`: {m}"));
        if let Some(rest) = s.strip_prefix("composite:") {
            let (a, b) = rest.split_once(',').ok_or_else(|| {
                bad("expected composite:P,Q (for instance composite:grid:4x4,random:50)")
            })?;
            let half = [size[0] / 2.0, size[1]];
            let left = CellSpec::parse(a, seed, half)?;
            let right = CellSpec::parse(b, seed.wrapping_add(1), half)?;
            if matches!(left, CellSpec::Composite { .. })
                || matches!(right, CellSpec::Composite { .. })
            {
                return Err(bad("composites do not nest"));
            }
            return Ok(CellSpec::Composite {
                left: Box::new(left),
                right: Box::new(right),
            });
        }
        let (kind, arg) = s
            .split_once(':')
            .ok_or_else(|| bad("expected random:N, grid:AxB or grid:N"))?;
        let num = |t: &str| -> Result<usize, PlanError> {
            t.trim()
                .parse::<usize>()
                .map_err(|_| bad("the count is not a whole number"))
        };
        match kind {
            "random" => {
                let count = num(arg)?;
                if count == 0 || count > MAX_SITES {
                    return Err(bad(&format!("count must be 1..={MAX_SITES}")));
                }
                Ok(CellSpec::Random { count, seed })
            }
            "grid" => {
                let (nx, ny) = match arg.split_once(['x', 'X']) {
                    Some((a, b)) => (num(a)?, num(b)?),
                    None => {
                        let n = num(arg)?;
                        if n == 0 || n > MAX_GRID_CELLS {
                            return Err(bad(&format!("grid:N takes 1..={MAX_GRID_CELLS} cells")));
                        }
                        grid_about(n, size[0] / size[1])
                    }
                };
                if nx == 0 || ny == 0 || nx > MAX_GRID || ny > MAX_GRID {
                    return Err(bad(&format!("grid sides must be 1..={MAX_GRID}")));
                }
                if nx * ny > MAX_GRID_CELLS {
                    return Err(bad(&format!("at most {MAX_GRID_CELLS} grid cells")));
                }
                Ok(CellSpec::Grid { nx, ny })
            }
            _ => Err(bad("unknown pattern (random, grid)")),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            CellSpec::Random { count, .. } => format!("random:{count}"),
            CellSpec::Grid { nx, ny } => format!("grid:{nx}x{ny}"),
            CellSpec::Composite { left, right } => {
                format!("composite:{},{}", left.describe(), right.describe())
            }
        }
    }

    /// Number of cells over the whole box.
    pub fn count(&self) -> usize {
        match self {
            CellSpec::Random { count, .. } => *count,
            CellSpec::Grid { nx, ny } => nx * ny,
            CellSpec::Composite { left, right } => left.count() + right.count(),
        }
    }
}

/// The grid of `grid:N`: A columns by B rows, about `n` cells in the
/// box's aspect `aspect` = X / Y, as the seed thesis counts its grid cases
/// (its "grid 104" on the 65 x 40 mm holed block is 13 x 8).
///
/// The rule: among A, B in 1..=[`MAX_GRID`] with A * B <= [`MAX_GRID_CELLS`],
/// take the pair with the smallest
/// `2 |ln(A B / n)| + |ln((A / B) / aspect)|`: the count off by a factor
/// weighs twice a cell stretched by the same factor, so an exact count
/// wins whenever one exists in a reasonable shape (for each B only
/// A = floor(n / B) and ceil(n / B) can win). Ties go to the count
/// closer to `n`, then to more columns. A zero, negative or non-finite
/// `aspect` counts as 1 (a square box).
///
/// The thesis's eight grid cases: cube (1:1) 64 -> 8 x 8 and 441 -> 21 x 21;
/// sphere (1:1) 81 -> 9 x 9 and 441 -> 21 x 21; holed block (65:40)
/// 104 -> 13 x 8 and 416 -> 26 x 16; bunny (86.4:66.9) 80 -> 10 x 8 and
/// 414 -> 23 x 18 (its text also calls that case 411; 411 gives 23 x 18
/// too). A prime count is not a strip: 101 on a cube is 10 x 10.
pub fn grid_about(n: usize, aspect: f64) -> (usize, usize) {
    let aspect = if aspect.is_finite() && aspect > 0.0 {
        aspect
    } else {
        1.0
    };
    let n = n.max(1);
    let target = n as f64;
    let mut best = (1usize, 1usize);
    let mut best_key = (f64::INFINITY, usize::MAX);
    for b in 1..=MAX_GRID.min(n) {
        let lo = (n / b).max(1);
        for a in [lo, lo + 1] {
            if a > MAX_GRID || a * b > MAX_GRID_CELLS {
                continue;
            }
            let count = (a * b) as f64;
            let cost =
                2.0 * (count / target).ln().abs() + ((a as f64 / b as f64) / aspect).ln().abs();
            let key = (cost, (a * b).abs_diff(n));
            // costs within 1e-9 are ties (ln rounding): the nearer count
            // wins, then the earlier pair (fewer rows: more columns)
            let better = if (key.0 - best_key.0).abs() <= 1e-9 {
                key.1 < best_key.1
            } else {
                key.0 < best_key.0
            };
            if better {
                best = (a, b);
                best_key = key;
            }
        }
    }
    best
}

/// Neighbours kept per site, nearest first (memory stays `N * NEAR_KEEP`);
/// a cell whose security radius reaches past them is finished by brute force.
pub const NEAR_KEEP: usize = 192;

/// Largest number of random sites accepted.
pub const MAX_SITES: usize = 5000;
/// Most grid cells accepted.
pub const MAX_GRID_CELLS: usize = 250_000;
/// Largest grid side accepted.
pub const MAX_GRID: usize = 1000;

/// A diagram edge, from vertex `a` to vertex `b`, with cell `left` on its
/// left and `right` on its right.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DEdge {
    pub a: u32,
    pub b: u32,
    pub left: u32,
    pub right: u32,
}

/// The cell diagram on one plane (inside the grown box). Edges on the box
/// sides are left out: they are always outside the solid.
#[derive(Clone, Debug, Default)]
pub struct Diagram {
    pub verts: Vec<(VKey, Pt)>,
    pub edges: Vec<DEdge>,
}

/// The splitmix64 generator of the random sites (shared with
/// gcz-traverse's graph generators): the same numbers on every platform.
pub use gcz_traverse::generate::SplitMix64;

/// Cells laid over a solid's box, ready to be cut at any height.
#[derive(Clone, Debug)]
pub struct Cells {
    pub spec: CellSpec,
    /// The solid's box in XY: `[min, max]`.
    pub xy: [Pt; 2],
    /// The grown box the diagram lives in (strictly contains `xy`).
    pub outer: [Pt; 2],
    pub kind: Kind,
}

#[derive(Clone, Debug)]
pub enum Kind {
    Power {
        sites: Vec<[f64; 3]>,
        /// For each site, the others sorted by 3D distance: (distance, id).
        near: Vec<Vec<(f64, u32)>>,
    },
    Grid {
        xs: Vec<f64>,
        ys: Vec<f64>,
    },
    Composite {
        /// x of the dividing line.
        split: f64,
        left: Box<Cells>,
        right: Box<Cells>,
        /// Cell ids of `right` are shifted by this.
        offset: u32,
    },
}

/// Label of the dividing line of a composite in diagram keys (not a box side).
pub const SPLIT: u32 = u32::MAX - 4;

impl Cells {
    /// Lays out `spec` over the box `bbox` (`min`/`max` in 3D).
    pub fn new(spec: &CellSpec, min: [f64; 3], max: [f64; 3]) -> Cells {
        let size = (max[0] - min[0]).max(max[1] - min[1]).max(1e-9);
        let m = 1.0 + 0.05 * size;
        let outer = [[min[0] - m, min[1] - m], [max[0] + m, max[1] + m]];
        Cells::with_outer(spec, min, max, outer)
    }

    fn with_outer(spec: &CellSpec, min: [f64; 3], max: [f64; 3], outer: [Pt; 2]) -> Cells {
        let xy = [[min[0], min[1]], [max[0], max[1]]];
        let kind = match spec {
            CellSpec::Composite { left, right } => {
                let split = 0.5 * (min[0] + max[0]);
                let l = Cells::with_outer(
                    left,
                    min,
                    [split, max[1], max[2]],
                    [outer[0], [split, outer[1][1]]],
                );
                let r = Cells::with_outer(
                    right,
                    [split, min[1], min[2]],
                    max,
                    [[split, outer[0][1]], outer[1]],
                );
                Kind::Composite {
                    split,
                    left: Box::new(l),
                    right: Box::new(r),
                    offset: left.count() as u32,
                }
            }
            &CellSpec::Random { count, seed } => {
                let mut rng = SplitMix64(seed);
                let sites: Vec<[f64; 3]> = (0..count)
                    .map(|_| {
                        let mut p = [0.0; 3];
                        for k in 0..3 {
                            p[k] = min[k] + rng.next_f64() * (max[k] - min[k]);
                        }
                        p
                    })
                    .collect();
                let cmp = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
                let near = (0..count)
                    .map(|i| {
                        let mut v: Vec<(f64, u32)> = (0..count)
                            .filter(|&j| j != i)
                            .map(|j| (d3(sites[i], sites[j]), j as u32))
                            .collect();
                        if v.len() > NEAR_KEEP {
                            v.select_nth_unstable_by(NEAR_KEEP, cmp);
                            v.truncate(NEAR_KEEP);
                            v.shrink_to_fit();
                        }
                        v.sort_by(cmp);
                        v
                    })
                    .collect();
                Kind::Power { sites, near }
            }
            &CellSpec::Grid { nx, ny } => {
                let line = |a: f64, b: f64, n: usize| -> Vec<f64> {
                    (0..=n).map(|k| a + (b - a) * k as f64 / n as f64).collect()
                };
                Kind::Grid {
                    xs: line(min[0], max[0], nx),
                    ys: line(min[1], max[1], ny),
                }
            }
        };
        Cells {
            spec: spec.clone(),
            xy,
            outer,
            kind,
        }
    }

    /// The diagram at height `h`.
    pub fn diagram(&self, h: f64) -> Diagram {
        match &self.kind {
            Kind::Power { sites, near } => power_diagram(sites, near, self.outer, h),
            Kind::Grid { xs, ys } => grid_diagram(xs, ys, self.outer),
            Kind::Composite {
                split,
                left,
                right,
                offset,
            } => self.composite_diagram(*split, left, right, *offset, h),
        }
    }

    /// Joins the two halves: their box sides on the dividing line become
    /// [`SPLIT`] (inside the solid), and the dividing line is cut at every
    /// vertex either half has on it, each piece between the cells of the
    /// two halves there (T-junctions are split, so a corner on the line is
    /// one node).
    fn composite_diagram(
        &self,
        split: f64,
        left: &Cells,
        right: &Cells,
        offset: u32,
        h: f64,
    ) -> Diagram {
        let mut d = Diagram::default();
        let relabel = |key: VKey, side_on_split: u32, off: u32| -> VKey {
            let mut k = key.map(|l| {
                if l == side_on_split {
                    SPLIT
                } else if l == PAD || is_side(l) {
                    l
                } else {
                    l + off
                }
            });
            k.sort_unstable();
            k
        };
        for (part, side, off) in [(left, SIDE0 + 1, 0), (right, SIDE0 + 3, offset)] {
            let sub = part.diagram(h);
            let base = d.verts.len() as u32;
            d.verts
                .extend(sub.verts.iter().map(|&(k, p)| (relabel(k, side, off), p)));
            d.edges.extend(sub.edges.iter().map(|e| DEdge {
                a: e.a + base,
                b: e.b + base,
                left: e.left + off,
                right: e.right + off,
            }));
        }
        // the dividing line, bottom to top
        let lo = self.outer[0][1];
        let hi = self.outer[1][1];
        d.verts.push(([SPLIT, SIDE0, PAD, PAD], [split, lo]));
        d.verts.push(([SPLIT, SIDE0 + 2, PAD, PAD], [split, hi]));
        let mut on: Vec<(f64, u32)> = d
            .verts
            .iter()
            .enumerate()
            .filter(|(_, (k, _))| k.contains(&SPLIT))
            .map(|(i, (_, p))| (p[1], i as u32))
            .collect();
        on.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let eps = 1e-9 * (1.0 + split.abs());
        for w in on.windows(2) {
            let (y0, a) = w[0];
            let (y1, b) = w[1];
            if y1 <= y0 {
                continue; // coincident vertices (box corners): nothing between
            }
            let ym = 0.5 * (y0 + y1);
            // going up along x = split: the left half is on the left
            d.edges.push(DEdge {
                a,
                b,
                left: left.owner([split - eps, ym], h),
                right: right.owner([split + eps, ym], h) + offset,
            });
        }
        d
    }

    /// The cell owning point `p` on plane `h` (nearest site in the power
    /// metric; brute force, used for islands no diagram edge crosses).
    pub fn owner(&self, p: Pt, h: f64) -> u32 {
        match &self.kind {
            Kind::Power { sites, .. } => {
                let mut best = (f64::INFINITY, 0u32);
                for (i, s) in sites.iter().enumerate() {
                    let d = (p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (h - s[2]).powi(2);
                    if d < best.0 {
                        best = (d, i as u32);
                    }
                }
                best.1
            }
            Kind::Grid { xs, ys } => {
                let nx = xs.len() - 1;
                let ix = xs[1..nx].partition_point(|&x| x <= p[0]);
                let iy = ys[1..ys.len() - 1].partition_point(|&y| y <= p[1]);
                (iy * nx + ix) as u32
            }
            Kind::Composite {
                split,
                left,
                right,
                offset,
            } => {
                if p[0] < *split {
                    left.owner(p, h)
                } else {
                    right.owner(p, h) + offset
                }
            }
        }
    }
}

#[inline]
fn d3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn key_of(mut v: [u32; 3]) -> VKey {
    v.sort_unstable();
    [v[0], v[1], v[2], PAD]
}

/// One power cell: a convex polygon, vertex `k` followed by the label of
/// the edge from vertex `k` to vertex `k + 1`.
type Poly = Vec<(Pt, u32)>;

/// Clips `poly` by `a . p <= c`; the new edge gets label `lab`.
fn clip(poly: &Poly, a: Pt, c: f64, lab: u32, out: &mut Poly) {
    out.clear();
    let n = poly.len();
    let f = |p: Pt| a[0] * p[0] + a[1] * p[1] - c;
    for k in 0..n {
        let (p, l) = poly[k];
        let (q, _) = poly[(k + 1) % n];
        let fp = f(p);
        let fq = f(q);
        let pin = fp <= 0.0;
        let qin = fq <= 0.0;
        if pin {
            out.push((p, l));
        }
        if pin != qin {
            let t = fp / (fp - fq);
            let x = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
            if pin {
                out.push((x, lab));
            } else {
                out.push((x, l));
            }
        }
    }
    // drop vertices that collapsed onto their predecessor
    if out.len() > 1 {
        let mut i = 0;
        while i < out.len() && out.len() > 1 {
            let j = (i + 1) % out.len();
            if out[i].0 == out[j].0 {
                let lab_j = out[j].1;
                out[i].1 = lab_j;
                out.remove(j);
                if j < i {
                    i -= 1;
                }
            } else {
                i += 1;
            }
        }
    }
    if out.len() < 3 {
        out.clear();
    }
}

fn box_poly(outer: [Pt; 2]) -> Poly {
    let [lo, hi] = outer;
    vec![
        ([lo[0], lo[1]], SIDE0),
        ([hi[0], lo[1]], SIDE0 + 1),
        ([hi[0], hi[1]], SIDE0 + 2),
        ([lo[0], hi[1]], SIDE0 + 3),
    ]
}

/// Coordinates of a power-diagram vertex from its key alone.
fn power_vertex(key: VKey, sites: &[[f64; 3]], outer: [Pt; 2], h: f64) -> Option<Pt> {
    let w = |i: u32| (h - sites[i as usize][2]).powi(2);
    let s2 = |i: u32| [sites[i as usize][0], sites[i as usize][1]];
    let mut cells = [0u32; 3];
    let mut nc = 0;
    let mut sides = [0u32; 3];
    let mut ns = 0;
    for &k in key.iter().filter(|&&k| k != PAD) {
        if is_side(k) {
            sides[ns] = k;
            ns += 1;
        } else if nc < 3 {
            cells[nc] = k;
            nc += 1;
        }
    }
    let side_line = |s: u32| -> (bool, f64) {
        // (is vertical x = c, c)
        match s - SIDE0 {
            0 => (false, outer[0][1]),
            1 => (true, outer[1][0]),
            2 => (false, outer[1][1]),
            _ => (true, outer[0][0]),
        }
    };
    match (nc, ns) {
        (3, 0) => {
            let (a, b, c) = (cells[0], cells[1], cells[2]);
            let sa = s2(a);
            let u = [s2(b)[0] - sa[0], s2(b)[1] - sa[1]];
            let v = [s2(c)[0] - sa[0], s2(c)[1] - sa[1]];
            let rb = u[0] * u[0] + u[1] * u[1] + w(b) - w(a);
            let rc = v[0] * v[0] + v[1] * v[1] + w(c) - w(a);
            let det = 2.0 * (u[0] * v[1] - u[1] * v[0]);
            let scale = (u[0] * u[0] + u[1] * u[1]) * (v[0] * v[0] + v[1] * v[1]);
            if det.abs() <= 1e-12 * scale.sqrt().max(1e-300) {
                return None;
            }
            Some([
                sa[0] + (rb * v[1] - rc * u[1]) / det,
                sa[1] + (u[0] * rc - v[0] * rb) / det,
            ])
        }
        (2, 1) => {
            let (a, b) = (cells[0], cells[1]);
            let sa = s2(a);
            let u = [s2(b)[0] - sa[0], s2(b)[1] - sa[1]];
            let r = u[0] * u[0] + u[1] * u[1] + w(b) - w(a);
            // 2 u . q = r, q = p - sa
            let (vert, c) = side_line(sides[0]);
            if vert {
                if u[1].abs() < 1e-300 {
                    return None;
                }
                let qx = c - sa[0];
                Some([c, sa[1] + (r - 2.0 * u[0] * qx) / (2.0 * u[1])])
            } else {
                if u[0].abs() < 1e-300 {
                    return None;
                }
                let qy = c - sa[1];
                Some([sa[0] + (r - 2.0 * u[1] * qy) / (2.0 * u[0]), c])
            }
        }
        (1, 2) => {
            let (v0, c0) = side_line(sides[0]);
            let (_, c1) = side_line(sides[1]);
            Some(if v0 { [c0, c1] } else { [c1, c0] })
        }
        _ => None,
    }
}

/// The power diagram of 3D sites cut by the plane `h`, in the box `outer`.
pub fn power_diagram(
    sites: &[[f64; 3]],
    near: &[Vec<(f64, u32)>],
    outer: [Pt; 2],
    h: f64,
) -> Diagram {
    use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
    let mut d = Diagram::default();
    let mut vid: HashMap<VKey, u32> = HashMap::default();
    let mut seen: HashSet<(VKey, VKey)> = HashSet::default();
    let mut poly = Vec::new();
    let mut tmp = Vec::new();
    for (i, si) in sites.iter().enumerate() {
        poly.clear();
        poly.extend(box_poly(outer));
        let wi = (h - si[2]).powi(2);
        let ci = si[0] * si[0] + si[1] * si[1] + wi;
        let radius = |poly: &Poly| -> f64 {
            poly.iter()
                .map(|(p, _)| (p[0] - si[0]).powi(2) + (p[1] - si[1]).powi(2) + wi)
                .fold(0.0, f64::max)
                .sqrt()
        };
        let mut r = radius(&poly);
        let mut done = false;
        let cut = |j: u32, poly: &mut Poly, tmp: &mut Poly| {
            let sj = sites[j as usize];
            let wj = (h - sj[2]).powi(2);
            let cj = sj[0] * sj[0] + sj[1] * sj[1] + wj;
            // pow_i <= pow_j  <=>  2 (s_j - s_i) . p <= c_j - c_i
            let a = [2.0 * (sj[0] - si[0]), 2.0 * (sj[1] - si[1])];
            clip(poly, a, cj - ci, j, tmp);
            std::mem::swap(poly, tmp);
        };
        for &(dij, j) in &near[i] {
            if dij >= 2.0 * r {
                done = true;
                break;
            }
            cut(j, &mut poly, &mut tmp);
            if poly.is_empty() {
                done = true;
                break;
            }
            r = radius(&poly);
        }
        if !done && near[i].len() + 1 < sites.len() {
            // the kept neighbours did not settle the cell: every other site
            let mut skip = vec![false; sites.len()];
            skip[i] = true;
            for &(_, j) in &near[i] {
                skip[j as usize] = true;
            }
            for (j, &sk) in skip.iter().enumerate() {
                if !sk && !poly.is_empty() {
                    cut(j as u32, &mut poly, &mut tmp);
                }
            }
        }
        if poly.is_empty() {
            continue;
        }
        let n = poly.len();
        let i32_ = i as u32;
        let keys: Vec<VKey> = (0..n)
            .map(|k| key_of([i32_, poly[(k + n - 1) % n].1, poly[k].1]))
            .collect();
        let mut ids = Vec::with_capacity(n);
        for k in 0..n {
            let key = keys[k];
            let id = *vid.entry(key).or_insert_with(|| {
                let p = power_vertex(key, sites, outer, h).unwrap_or(poly[k].0);
                d.verts.push((key, p));
                (d.verts.len() - 1) as u32
            });
            ids.push(id);
        }
        for k in 0..n {
            let lab = poly[k].1;
            if is_side(lab) {
                continue;
            }
            let (ka, kb) = (keys[k], keys[(k + 1) % n]);
            let pair = if ka < kb { (ka, kb) } else { (kb, ka) };
            if ka == kb || !seen.insert(pair) {
                continue;
            }
            d.edges.push(DEdge {
                a: ids[k],
                b: ids[(k + 1) % n],
                left: i32_,
                right: lab,
            });
        }
    }
    d
}

/// The grid diagram: interior grid lines, extended to the grown box.
/// Cell `(ix, iy)` has id `iy * nx + ix`.
pub fn grid_diagram(xs: &[f64], ys: &[f64], outer: [Pt; 2]) -> Diagram {
    let nx = xs.len() - 1;
    let ny = ys.len() - 1;
    let cell = |ix: usize, iy: usize| (iy * nx + ix) as u32;
    let mut d = Diagram::default();
    // node levels: outer bottom, interior lines, outer top
    let mut gx = vec![outer[0][0]];
    gx.extend_from_slice(&xs[1..nx]);
    gx.push(outer[1][0]);
    let mut gy = vec![outer[0][1]];
    gy.extend_from_slice(&ys[1..ny]);
    gy.push(outer[1][1]);
    // vertex (a, b) at (gx[a], gy[b]); only where at least one coordinate is
    // an interior line.
    let mut index = vec![u32::MAX; gx.len() * gy.len()];
    let at = |a: usize, b: usize| b * gx.len() + a;
    for b in 0..gy.len() {
        for a in 0..gx.len() {
            let ia = a > 0 && a < nx;
            let ib = b > 0 && b < ny;
            if !(ia || ib) {
                continue;
            }
            let key: VKey = if ia && ib {
                let mut k = [
                    cell(a - 1, b - 1),
                    cell(a, b - 1),
                    cell(a - 1, b),
                    cell(a, b),
                ];
                k.sort_unstable();
                k
            } else if ia {
                let (iy, side) = if b == 0 {
                    (0, SIDE0)
                } else {
                    (ny - 1, SIDE0 + 2)
                };
                let mut k = [cell(a - 1, iy), cell(a, iy), side, PAD];
                k.sort_unstable();
                k
            } else {
                let (ix, side) = if a == 0 {
                    (0, SIDE0 + 3)
                } else {
                    (nx - 1, SIDE0 + 1)
                };
                let mut k = [cell(ix, b - 1), cell(ix, b), side, PAD];
                k.sort_unstable();
                k
            };
            index[at(a, b)] = d.verts.len() as u32;
            d.verts.push((key, [gx[a], gy[b]]));
        }
    }
    // vertical lines x = gx[a], a interior, going up: left cell ix = a-1
    for a in 1..nx {
        for b in 0..ny {
            d.edges.push(DEdge {
                a: index[at(a, b)],
                b: index[at(a, b + 1)],
                left: cell(a - 1, b),
                right: cell(a, b),
            });
        }
    }
    // horizontal lines y = gy[b], b interior, going +x: left = above (b)
    for b in 1..ny {
        for a in 0..nx {
            d.edges.push(DEdge {
                a: index[at(a, b)],
                b: index[at(a + 1, b)],
                left: cell(a, b),
                right: cell(a, b - 1),
            });
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: [f64; 2] = [30.0, 30.0];

    #[test]
    fn parse_specs() {
        assert_eq!(
            CellSpec::parse("grid:21x21", 0, SQUARE).unwrap(),
            CellSpec::Grid { nx: 21, ny: 21 }
        );
        assert_eq!(
            CellSpec::parse("grid:13x8", 0, SQUARE).unwrap(),
            CellSpec::Grid { nx: 13, ny: 8 }
        );
        // grid:N counts cells: 441 on a square box is 21 x 21
        assert_eq!(
            CellSpec::parse("grid:441", 0, SQUARE).unwrap(),
            CellSpec::Grid { nx: 21, ny: 21 }
        );
        assert_eq!(
            CellSpec::parse("random:100", 7, SQUARE).unwrap(),
            CellSpec::Random {
                count: 100,
                seed: 7
            }
        );
        for bad in [
            "grid",
            "grid:0",
            "random:-1",
            "random:99999999",
            "hex:3",
            "grid:3x",
            "grid:0x4",
            "grid:250001",
            "grid:1001x1",
        ] {
            assert!(CellSpec::parse(bad, 0, SQUARE).is_err(), "{bad}");
        }
    }

    #[test]
    fn grid_n_gives_the_thesis_cases() {
        // (solid's X, Y extent in mm, the thesis's count, its grid)
        let block = [65.0, 40.0];
        let bunny = [86.4, 66.9];
        for (size, n, grid) in [
            (SQUARE, 64, (8, 8)),          // cube, Table 4.6
            (SQUARE, 441, (21, 21)),       // cube, Table 4.7
            ([40.0, 40.0], 81, (9, 9)),    // sphere, Table 4.10
            ([40.0, 40.0], 441, (21, 21)), // sphere, Table 4.11
            (block, 104, (13, 8)),         // holed block, Table 4.14
            (block, 416, (26, 16)),        // holed block, Table 4.15
            (bunny, 80, (10, 8)),          // bunny, Table 4.18
            (bunny, 414, (23, 18)),        // bunny, Table 4.19
            (bunny, 411, (23, 18)),        // the same case as its text counts it
        ] {
            let want = CellSpec::Grid {
                nx: grid.0,
                ny: grid.1,
            };
            let s = format!("grid:{n}");
            assert_eq!(
                CellSpec::parse(&s, 0, size).unwrap(),
                want,
                "{s} on {size:?}"
            );
            assert_eq!(grid_about(n, size[0] / size[1]), grid, "{s} on {size:?}");
        }
    }

    #[test]
    fn grid_n_follows_the_aspect_and_avoids_strips() {
        assert_eq!(grid_about(101, 1.0), (10, 10)); // prime: not 101 x 1
        assert_eq!(grid_about(1, 1.0), (1, 1));
        assert_eq!(grid_about(2, 1.0), (2, 1));
        assert_eq!(grid_about(100, 4.0), (20, 5));
        assert_eq!(grid_about(100, 0.25), (5, 20));
        assert_eq!(grid_about(64, f64::NAN), (8, 8));
        assert_eq!(grid_about(64, 0.0), (8, 8));
        // the largest count stays inside the limits
        let (a, b) = grid_about(MAX_GRID_CELLS, 1000.0);
        assert!(a <= MAX_GRID && b <= MAX_GRID && a * b <= MAX_GRID_CELLS);
        // a composite's halves are each half as wide: grid:36 on the left
        // half of a 60 x 30 box (30 x 30) is 6 x 6, not 9 x 4
        match CellSpec::parse("composite:grid:36,grid:2x2", 0, [60.0, 30.0]).unwrap() {
            CellSpec::Composite { left, .. } => {
                assert_eq!(*left, CellSpec::Grid { nx: 6, ny: 6 })
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn describe_names_both_sides() {
        // a square grid is named grid:NxN, never grid:N (which counts cells)
        assert_eq!(CellSpec::Grid { nx: 8, ny: 8 }.describe(), "grid:8x8");
        let g = CellSpec::parse("grid:104", 0, [65.0, 40.0]).unwrap();
        assert_eq!(g.describe(), "grid:13x8");
        assert_eq!(CellSpec::parse(&g.describe(), 0, SQUARE).unwrap(), g);
    }

    #[test]
    fn splitmix_is_the_reference_sequence() {
        // First outputs of splitmix64 seeded with 0 (reference values of the
        // published algorithm).
        let mut r = SplitMix64(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn grid_diagram_counts() {
        let c = Cells::new(
            &CellSpec::Grid { nx: 3, ny: 2 },
            [0.0; 3],
            [30.0, 20.0, 1.0],
        );
        let d = c.diagram(0.5);
        // vertical interior lines: 2, each with 2 pieces; horizontal: 1 with 3
        assert_eq!(d.edges.len(), 2 * 2 + 3);
        // vertices: 2 interior crossings + 4 ends of verticals + 2 ends of the horizontal
        assert_eq!(d.verts.len(), 2 + 4 + 2);
        assert!(d.verts.iter().any(|(_, p)| *p == [10.0, 10.0]));
        assert_eq!(c.owner([25.0, 15.0], 0.0), 5);
    }

    /// Brute-force check of the power diagram: at sample points, the owner
    /// found by scanning every site (3D distance) must be the cell whose
    /// polygon contains the point.
    fn check_power(count: usize, seed: u64, h: f64) {
        let c = Cells::new(
            &CellSpec::Random { count, seed },
            [0.0; 3],
            [30.0, 30.0, 30.0],
        );
        let Kind::Power { sites, near } = &c.kind else {
            unreachable!()
        };
        // rebuild cell polygons (the same clipping as power_diagram)
        let mut rng = SplitMix64(seed ^ 0xABCD);
        let d = power_diagram(sites, near, c.outer, h);
        assert!(!d.edges.is_empty());
        for _ in 0..400 {
            let p = [rng.next_f64() * 30.0, rng.next_f64() * 30.0];
            let owner = c.owner(p, h);
            // p must be on the left of every edge with left == owner and on
            // the right of every edge with right == owner, measured as the
            // power inequality along each bisector.
            for e in &d.edges {
                let (pa, pb) = (d.verts[e.a as usize].1, d.verts[e.b as usize].1);
                let side = crate::geom::orient(pa, pb, p);
                if e.left == owner || e.right == owner {
                    // the bisector line separates: the owner's side
                    let other = if e.left == owner { e.right } else { e.left };
                    let pw = |i: u32| {
                        let s = sites[i as usize];
                        (p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (h - s[2]).powi(2)
                    };
                    assert!(pw(owner) <= pw(other) + 1e-9);
                    let want_left = e.left == owner;
                    // tolerate points extremely close to the bisector
                    let len = crate::geom::dist(pa, pb).max(1e-9);
                    if (side / len).abs() > 1e-7 {
                        assert_eq!(side > 0.0, want_left, "edge {e:?} point {p:?}");
                    }
                }
            }
        }
        // and every vertex is equidistant (power) from its cells
        for (k, p) in &d.verts {
            let cs: Vec<u32> = k
                .iter()
                .copied()
                .filter(|&x| x != PAD && !is_side(x))
                .collect();
            let pw: Vec<f64> = cs
                .iter()
                .map(|&i| {
                    let s = sites[i as usize];
                    (p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (h - s[2]).powi(2)
                })
                .collect();
            for w in &pw {
                assert!((w - pw[0]).abs() < 1e-6 * pw[0].max(1.0), "{k:?} {pw:?}");
            }
            // no other site is closer than the vertex's own cells
            let own = pw[0];
            for s in sites {
                let q = (p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (h - s[2]).powi(2);
                assert!(
                    q >= own - 1e-6 * own.max(1.0),
                    "vertex {k:?} has a closer site"
                );
            }
        }
    }

    #[test]
    fn truncated_neighbour_lists_fall_back_to_all_sites() {
        // more sites than NEAR_KEEP, crowded in one corner plus a few far
        // ones whose cells need distant neighbours
        let mut sites: Vec<[f64; 3]> = Vec::new();
        let mut rng = SplitMix64(9);
        for _ in 0..400 {
            sites.push([
                rng.next_f64() * 3.0,
                rng.next_f64() * 3.0,
                rng.next_f64() * 30.0,
            ]);
        }
        for k in 0..5 {
            sites.push([29.0, 6.0 * k as f64, 15.0]);
        }
        let cmp = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let near: Vec<Vec<(f64, u32)>> = (0..sites.len())
            .map(|i| {
                let mut v: Vec<(f64, u32)> = (0..sites.len())
                    .filter(|&j| j != i)
                    .map(|j| (d3(sites[i], sites[j]), j as u32))
                    .collect();
                v.sort_by(cmp);
                v.truncate(NEAR_KEEP);
                v
            })
            .collect();
        let full: Vec<Vec<(f64, u32)>> = (0..sites.len())
            .map(|i| {
                let mut v: Vec<(f64, u32)> = (0..sites.len())
                    .filter(|&j| j != i)
                    .map(|j| (d3(sites[i], sites[j]), j as u32))
                    .collect();
                v.sort_by(cmp);
                v
            })
            .collect();
        let outer = [[-2.5, -2.5], [32.5, 32.5]];
        let a = power_diagram(&sites, &near, outer, 15.0);
        let b = power_diagram(&sites, &full, outer, 15.0);
        let ka: std::collections::BTreeSet<VKey> = a.verts.iter().map(|v| v.0).collect();
        let kb: std::collections::BTreeSet<VKey> = b.verts.iter().map(|v| v.0).collect();
        assert_eq!(ka, kb);
        assert_eq!(a.edges.len(), b.edges.len());
    }

    #[test]
    fn power_diagram_matches_brute_force() {
        check_power(100, 7, 15.05);
        check_power(400, 3, 0.05);
        check_power(10, 1, 29.95);
        check_power(2, 5, 10.0);
        // planes through a site's own height (its weight is zero there)
        for seed in [7u64, 8, 9] {
            let c = Cells::new(&CellSpec::Random { count: 100, seed }, [0.0; 3], [30.0; 3]);
            let Kind::Power { sites, .. } = &c.kind else {
                unreachable!()
            };
            check_power(100, seed, sites[seed as usize][2]);
        }
    }

    /// At the height of a site, its power cell contains its own projection.
    #[test]
    fn site_owns_its_projection_at_its_height() {
        let c = Cells::new(
            &CellSpec::Random {
                count: 60,
                seed: 11,
            },
            [0.0; 3],
            [30.0; 3],
        );
        let Kind::Power { sites, .. } = &c.kind else {
            unreachable!()
        };
        for (i, s) in sites.iter().enumerate() {
            assert_eq!(c.owner([s[0], s[1]], s[2]), i as u32);
        }
    }
}
