//! Whether a [`PathFile`] is a doubled plan: the Voronoi planner's walks
//! print every edge twice (once each way), so each pass should deposit
//! half a line's volume. `gcz from-paths` uses this to default to half
//! volume on such files.

use crate::format::{Geometry, PathFile, Step};
use std::collections::HashMap;

/// How many times each edge (an unordered pair of node numbers, joined by
/// the path without a `G` between them) is printed in `g`. A node repeated
/// back to back is not an edge.
fn edge_counts(g: &Geometry) -> HashMap<(u32, u32), u32> {
    let mut counts = HashMap::new();
    let mut prev: Option<u32> = None;
    for s in &g.path {
        match *s {
            Step::Travel => prev = None,
            Step::Node(n) => {
                if let Some(p) = prev.filter(|&p| p != n) {
                    *counts.entry((p.min(n), p.max(n))).or_insert(0) += 1;
                }
                prev = Some(n);
            }
        }
    }
    counts
}

impl PathFile {
    /// The rule: a file is doubled when it has at least one edge and, on
    /// every layer, every edge is printed exactly twice. A slicer's G-code
    /// converted with to-paths prints most edges once, so it is not.
    ///
    /// ```
    /// use gcz_paths::PathFile;
    /// // a triangle walked round twice: every edge twice
    /// let twice = PathFile::read(b"0 1 2 0 1 2 0\n", b"0,0 1,0 0,1 0.2\n")?;
    /// assert!(twice.is_doubled());
    /// let once = PathFile::read(b"0 1 2 0\n", b"0,0 1,0 0,1 0.2\n")?;
    /// assert!(!once.is_doubled());
    /// # Ok::<(), gcz_paths::ReadError>(())
    /// ```
    pub fn is_doubled(&self) -> bool {
        let mut any = false;
        let mut last: Option<&Geometry> = None;
        for l in &self.layers {
            let g: &Geometry = &l.geometry;
            // a 2.5D layer shares the geometry of the one before
            if last.is_some_and(|p| std::ptr::eq(p, g)) {
                continue;
            }
            last = Some(g);
            let counts = edge_counts(g);
            if counts.values().any(|&c| c != 2) {
                return false;
            }
            any |= !counts.is_empty();
        }
        any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubled_rule() {
        let read = |p: &[u8], c: &[u8]| PathFile::read(p, c).unwrap();
        // the thesis's example: 1-2 and 2-0 twice, 3-2 twice, on both layers
        let thesis = read(
            b"1 2 0 2 1 G 3 2 3\n3 2 3\n",
            b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\nx x 1.85,2.20 2.95,1.60 5.10\n",
        );
        assert!(thesis.is_doubled());
        // one edge three times
        assert!(!read(b"0 1 0 1\n", b"0,0 1,0 0.2\n").is_doubled());
        // a second layer printed once
        assert!(!read(b"0 1 0\n0 1\n", b"0,0 1,0 0.2\n0,0 1,0 0.4\n").is_doubled());
        // 2.5D layers repeat the doubled one
        assert!(read(b"0 1 0\n\n\n", b"0,0 1,0 0.2\n0.4\n0.6\n").is_doubled());
        // a travel splits the pair: 0-1 once, then 1-0 once = twice
        assert!(read(b"0 1 G 1 0\n", b"0,0 1,0 0.2\n").is_doubled());
        assert!(!read(b"0 1 G 0 2\n", b"0,0 1,0 0,1 0.2\n").is_doubled());
        // nothing printed: not a doubled plan
        assert!(!PathFile::default().is_doubled());
    }
}
