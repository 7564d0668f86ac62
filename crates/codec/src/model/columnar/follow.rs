//! The follow predictor's geometry (FORMAT.md 7.2): hash grids over the
//! previous layer's path and travels, and the follow move of a line.

use super::*;

/// The follow predictor trusts its expected point within
/// `2^(cell shift - NEAR_SHIFT)` units.
pub(super) const NEAR_SHIFT: u32 = 4;

/// Most points a layer's path keeps for the follow predictor.
pub(super) const MAX_PATH_POINTS: usize = 1 << 18;
/// Buckets of the follow predictor's hash grid.
pub(super) const GRID_BUCKETS: usize = 1 << 12;
/// Travels kept per layer, and the buckets of their grid.
pub(super) const MAX_TRAVELS: usize = 1 << 16;
pub(super) const TRAVEL_BUCKETS: usize = 1 << 10;

/// log2 of the follow grid's cell size for a letter with `decimals`
/// fraction digits: the largest power of two not above one mm's units.
pub(super) fn cell_shift(decimals: u8) -> u32 {
    POW10[decimals.min(18) as usize].ilog2()
}

/// Hash bucket of grid cell `(cx, cy)`.
#[inline(always)]
pub(super) fn bucket_of(cx: i64, cy: i64) -> usize {
    let h = (cx as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((cy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
    (h >> 52) as usize & (GRID_BUCKETS - 1)
}

/// A hash grid over a list of points (the follow and travel grids of
/// FORMAT.md 7.2): cells of `2^sx x 2^sy` units, `bucket_of` the cell
/// masked to the grid's bucket count, each bucket a chain of point indices.
#[derive(Clone, Default)]
pub(super) struct PointGrid {
    /// Bucket heads and chain links (`u32::MAX` ends a chain).
    pub(super) head: Vec<u32>,
    pub(super) next: Vec<u32>,
}

impl PointGrid {
    /// Rebuilds the grid over `pts` (in order: each point is put at the
    /// head of its bucket's chain) with `buckets` (a power of two) buckets.
    pub(super) fn rebuild(
        &mut self,
        buckets: usize,
        sx: u32,
        sy: u32,
        pts: impl Iterator<Item = [i64; 2]>,
    ) {
        self.head.clear();
        self.head.resize(buckets, u32::MAX);
        self.next.clear();
        for (i, [x, y]) in pts.enumerate() {
            let c = bucket_of(x >> sx, y >> sy) & (buckets - 1);
            self.next.push(self.head[c]);
            self.head[c] = i as u32;
        }
    }

    /// The index of the point with the smallest `|dx| + |dy|` to `p` among
    /// the chains of the 9 cells around it (ties: the lowest index);
    /// `usize::MAX` if they are empty. `at(k)` is point `k`.
    #[inline(always)]
    pub(super) fn nearest(
        &self,
        p: [i64; 2],
        sx: u32,
        sy: u32,
        at: impl Fn(usize) -> [i64; 2],
    ) -> usize {
        if self.head.is_empty() {
            return usize::MAX;
        }
        let mask = self.head.len() - 1;
        let [x, y] = p;
        let (cx, cy) = (x >> sx, y >> sy);
        let mut best = usize::MAX;
        let mut best_d = u64::MAX;
        for dy in [-1i64, 0, 1] {
            for dx in [-1i64, 0, 1] {
                let mut i = self.head[bucket_of(cx.wrapping_add(dx), cy.wrapping_add(dy)) & mask];
                while i != u32::MAX {
                    let k = i as usize;
                    let q = at(k);
                    let d = q[0]
                        .wrapping_sub(x)
                        .unsigned_abs()
                        .saturating_add(q[1].wrapping_sub(y).unsigned_abs());
                    if d < best_d || (d == best_d && k < best) {
                        best_d = d;
                        best = k;
                    }
                    i = self.next[k];
                }
            }
        }
        best
    }
}

impl Predictor {
    /// The current layer's path becomes the reference.
    pub(super) fn new_reference(&mut self) {
        std::mem::swap(&mut self.ref_pts, &mut self.cur_pts);
        self.cur_pts.clear();
        self.ptr = usize::MAX;
        let (sx, sy) = (self.sx, self.sy);
        self.grid
            .rebuild(GRID_BUCKETS, sx, sy, self.ref_pts.iter().copied());
        if self.travel_on {
            std::mem::swap(&mut self.ref_trv, &mut self.cur_trv);
            self.cur_trv.clear();
            self.trv_grid.rebuild(
                TRAVEL_BUCKETS,
                sx,
                sy,
                self.ref_trv.iter().map(|t| [t[0], t[1]]),
            );
        }
    }

    /// The follow move of a line without E (TRAVEL_FOLLOW): the move of the
    /// reference layer's travel whose start is nearest to `start` among
    /// those in the 3 x 3 grid cells around it (ties: the lowest index);
    /// `[0, 0]` if none.
    pub(super) fn travel_move(&self) -> [i64; 2] {
        if self.ref_trv.is_empty() {
            return [0, 0];
        }
        let best = self.trv_grid.nearest(self.start, self.sx, self.sy, |k| {
            [self.ref_trv[k][0], self.ref_trv[k][1]]
        });
        match self.ref_trv.get(best) {
            Some(t) => [t[2].wrapping_sub(t[0]), t[3].wrapping_sub(t[1])],
            None => [0, 0],
        }
    }

    /// The follow move for a line starting at `start`: the step after the
    /// reference point that continues the expected one (or, failing that,
    /// the nearest in the 3 x 3 grid cells around `start`).
    #[inline]
    pub(super) fn follow_move(&mut self) -> [i64; 2] {
        let n = self.ref_pts.len();
        if n == 0 {
            return [0, 0];
        }
        let [x, y] = self.start;
        // The expected point counts only if it is within 1/16 of a cell
        // (otherwise the nearest point predicts better).
        let near = |p: [i64; 2]| {
            (p[0].wrapping_sub(x).unsigned_abs() >> self.sx.saturating_sub(NEAR_SHIFT)) == 0
                && (p[1].wrapping_sub(y).unsigned_abs() >> self.sy.saturating_sub(NEAR_SHIFT)) == 0
        };
        let k = if self.ptr < n && near(self.ref_pts[self.ptr]) {
            self.ptr
        } else {
            self.grid
                .nearest(self.start, self.sx, self.sy, |k| self.ref_pts[k])
        };
        if k < n && k + 1 < n {
            self.ptr = k + 1;
            let (a, b) = (self.ref_pts[k], self.ref_pts[k + 1]);
            [b[0].wrapping_sub(a[0]), b[1].wrapping_sub(a[1])]
        } else {
            self.ptr = usize::MAX;
            [0, 0]
        }
    }
}
