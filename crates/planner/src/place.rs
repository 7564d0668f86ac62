//! Where a plan sits on the printer (`gcz plan --bed`, `--offset`,
//! `--max-z`, `--no-prime`).
//!
//! The planner works in the solid's own coordinates (the cube at
//! `[0,30]^3`), and paths.txt / corners.txt keep them, so the thesis's
//! figures and file sizes stay reproducible; only the G-code is moved onto
//! the bed ([`Placement::shift`], applied by [`write_gcode`]). By default
//! the part's X/Y box is centred on the bed; an offset puts its min corner
//! at a given point instead. A part that does not fit the bed or the
//! printer's Z height is refused, and so is one that would be printed over
//! the prime line.

use crate::plan::Plan;
use crate::solid::Bbox3;
use crate::PlanError;
use gcz_paths::{fmt_mm as mm, GcodeWriter, PathFile, PrintSettings, SolidLines};

/// Where the part goes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Placement {
    /// Added to every X/Y of the plan in the G-code, mm (rounded to
    /// 0.001 mm, the planner's coordinate precision).
    pub shift: [f64; 2],
    /// The part's X/Y box on the bed, mm.
    pub min: [f64; 2],
    pub max: [f64; 2],
}

fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// Places the part of box `bb` on the bed of `s` (`s.bed`, `s.max_z`):
/// centred, or with its min corner at `offset`. Refuses (an input error)
/// a part taller than `s.max_z` or outside the bed.
pub fn place(
    bb: &Bbox3,
    s: &PrintSettings,
    offset: Option<[f64; 2]>,
) -> Result<Placement, PlanError> {
    let ext = [bb.max[0] - bb.min[0], bb.max[1] - bb.min[1]];
    let height = bb.max[2] - bb.min[2];
    let bed = s.bed;
    let bed_text = format!("{} x {} mm bed (--bed)", mm(bed[0]), mm(bed[1]));
    if height > s.max_z {
        return Err(PlanError::Input(format!(
            "the part is {} mm tall and does not fit under the printer's Z height of {} mm (--max-z)",
            mm(height),
            mm(s.max_z)
        )));
    }
    let target = match offset {
        Some(o) => o,
        None => {
            if ext[0] > bed[0] || ext[1] > bed[1] {
                return Err(PlanError::Input(format!(
                    "the part is {} x {} mm (X x Y) and does not fit the {bed_text}",
                    mm(ext[0]),
                    mm(ext[1])
                )));
            }
            [(bed[0] - ext[0]) / 2.0, (bed[1] - ext[1]) / 2.0]
        }
    };
    let shift = [round3(target[0] - bb.min[0]), round3(target[1] - bb.min[1])];
    let p = Placement {
        shift,
        min: [bb.min[0] + shift[0], bb.min[1] + shift[1]],
        max: [bb.max[0] + shift[0], bb.max[1] + shift[1]],
    };
    let eps = 1e-9;
    if p.min[0] < -eps || p.min[1] < -eps || p.max[0] > bed[0] + eps || p.max[1] > bed[1] + eps {
        return Err(PlanError::Input(format!(
            "the part, {} x {} mm at --offset {},{}, spans X {} to {} and Y {} to {} mm, outside the {bed_text}",
            mm(ext[0]),
            mm(ext[1]),
            mm(target[0]),
            mm(target[1]),
            mm(p.min[0]),
            mm(p.max[0]),
            mm(p.min[1]),
            mm(p.max[1])
        )));
    }
    Ok(p)
}

/// Clearance kept between the part's lines and the prime line's, mm.
pub const PRIME_CLEARANCE_MM: f64 = 2.0;

/// Refuses a placement whose part comes within [`PRIME_CLEARANCE_MM`]
/// (line edges to line edges) of the prime line of `s`.
pub fn check_prime_line(p: &Placement, s: &PrintSettings) -> Result<(), PlanError> {
    let (x0, x1, y0, y1) = s.prime_line_box();
    let m = s.line_width + PRIME_CLEARANCE_MM;
    let apart =
        p.max[0] + m <= x0 || p.min[0] - m >= x1 || p.max[1] + m <= y0 || p.min[1] - m >= y1;
    if apart {
        return Ok(());
    }
    Err(PlanError::Input(format!(
        "the part at X {} to {} and Y {} to {} mm comes within {} mm of the prime line on the bed's front edge (X {} to {}, Y {} to {} mm): place it with --offset or leave the prime line out with --no-prime",
        mm(p.min[0]),
        mm(p.max[0]),
        mm(p.min[1]),
        mm(p.max[1]),
        mm(PRIME_CLEARANCE_MM),
        mm(x0),
        mm(x1),
        mm(y0),
        mm(y1)
    )))
}

/// The G-code of `pf` with a skirt at `skirt` mm (see [`with_skirt`]) and
/// the `solid` lines (skins) after each layer's path, moved by `shift`
/// (gcz-paths' generator, as `gcz from-paths`, with `s`).
pub fn write_gcode(
    pf: &PathFile,
    s: &PrintSettings,
    shift: [f64; 2],
    skirt: Option<f64>,
    solid: Option<&SolidLines>,
) -> Result<Vec<u8>, String> {
    let w = GcodeWriter::new(s.clone()).map_err(|e| e.to_string())?;
    let skirted = match skirt {
        Some(d) => with_skirt(pf, d),
        None => None,
    };
    let pf = skirted.as_ref().unwrap_or(pf);
    let write = |pf: &PathFile, solid: Option<&SolidLines>| {
        let mut out = Vec::new();
        w.write_solid_to(pf, solid, &mut out)
            .map(|_| out)
            .map_err(|e| e.to_string())
    };
    if shift == [0.0, 0.0] {
        return write(pf, solid);
    }
    let moved = pf
        .translated(shift[0], shift[1])
        .ok_or_else(|| "the placed plan has a coordinate that is not finite".to_string())?;
    let moved_solid = solid.map(|sl| SolidLines {
        extrusion_multiplier: sl.extrusion_multiplier,
        layers: sl
            .layers
            .iter()
            .map(|l| {
                l.iter()
                    .map(|line| {
                        line.iter()
                            .map(|p| [p[0] + shift[0], p[1] + shift[1]])
                            .collect()
                    })
                    .collect()
            })
            .collect(),
    });
    write(&moved, moved_solid.as_ref())
}

/// The skin lines of `plan` for [`write_gcode`], extruded at
/// `extrusion_multiplier` (once each, full volume), or `None` when the
/// plan has none.
pub fn solid_lines(plan: &Plan, extrusion_multiplier: f64) -> Option<SolidLines> {
    if plan.layers.iter().all(|l| l.skin.is_empty()) {
        return None;
    }
    Some(SolidLines {
        extrusion_multiplier,
        layers: plan.layers.iter().map(|l| l.skin.clone()).collect(),
    })
}

/// Default distance of the skirt from the first layer, mm.
pub const SKIRT_DISTANCE_MM: f64 = 3.0;
/// Range of the skirt distance, mm.
pub const SKIRT_RANGE_MM: (f64, f64) = (0.5, 50.0);

/// Refuses, before planning, a skirt at `distance` around the part's X/Y
/// box that would leave the bed or come within [`PRIME_CLEARANCE_MM`] of
/// the prime line (`prime`). The skirt goes round the first layer, which
/// is inside the box, so the check is on the safe side.
pub fn check_skirt(
    p: &Placement,
    s: &PrintSettings,
    distance: f64,
    prime: bool,
) -> Result<(), PlanError> {
    let grown = Placement {
        shift: p.shift,
        min: [p.min[0] - distance, p.min[1] - distance],
        max: [p.max[0] + distance, p.max[1] + distance],
    };
    let off = grown.min[0] < 0.0
        || grown.min[1] < 0.0
        || grown.max[0] > s.bed[0]
        || grown.max[1] > s.bed[1];
    let near_prime = prime && check_prime_line(&grown, s).is_err();
    if !off && !near_prime {
        return Ok(());
    }
    Err(PlanError::Input(format!(
        "the skirt {} mm around the part, X {} to {} and Y {} to {} mm, {}: place the part with --offset or leave the skirt out with --no-skirt",
        mm(distance),
        mm(grown.min[0]),
        mm(grown.max[0]),
        mm(grown.min[1]),
        mm(grown.max[1]),
        if off {
            format!("is not on the {} x {} mm bed (--bed)", mm(s.bed[0]), mm(s.bed[1]))
        } else {
            format!("comes within {} mm of the prime line", mm(PRIME_CLEARANCE_MM))
        }
    )))
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The convex hull of `pts`, counter-clockwise, without collinear points
/// (Andrew's monotone chain); 1 or 2 points for degenerate input.
pub fn convex_hull(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = pts
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    v.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    v.dedup();
    if v.len() < 3 {
        return v;
    }
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * v.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(v.iter())
        } else {
            Box::new(v.iter().rev())
        };
        for &p in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

/// A closed loop at `distance` outside the convex hull of `pts` (the hull
/// grown by a disc: straight sides joined by arcs of at most 15 degrees),
/// counter-clockwise, the first point not repeated.
pub fn skirt_loop(pts: &[[f64; 2]], distance: f64) -> Vec<[f64; 2]> {
    let h = convex_hull(pts);
    let step = 15f64.to_radians();
    let arc = |out: &mut Vec<[f64; 2]>, c: [f64; 2], a0: f64, sweep: f64| {
        let n = (sweep / step).ceil().max(1.0) as usize;
        for k in 0..=n {
            let a = a0 + sweep * k as f64 / n as f64;
            out.push([c[0] + distance * a.cos(), c[1] + distance * a.sin()]);
        }
    };
    let mut out = Vec::new();
    match h.len() {
        0 => {}
        1 => {
            arc(&mut out, h[0], 0.0, std::f64::consts::TAU);
            out.pop();
        }
        n => {
            // outward normal angle of edge i (h[i] -> h[i+1]) of a CCW polygon
            let normal = |i: usize| {
                let (a, b) = (h[i], h[(i + 1) % n]);
                (-(b[0] - a[0])).atan2(b[1] - a[1])
            };
            for (i, &v) in h.iter().enumerate() {
                let (a0, a1) = (normal((i + n - 1) % n), normal(i));
                let sweep = (a1 - a0).rem_euclid(std::f64::consts::TAU);
                arc(&mut out, v, a0, sweep);
            }
        }
    }
    out
}

/// `pf` with a skirt printed first on its first printed layer: one loop at
/// `distance` around the convex hull of that layer's nodes, starting at
/// the loop's point nearest to the layer's first node, then a travel to
/// the part. The skirt's nodes get numbers after the layer's own (3
/// decimals). `None` when `pf` prints nothing.
pub fn with_skirt(pf: &PathFile, distance: f64) -> Option<PathFile> {
    use gcz_paths::{Coord, Geometry, Point, Step};
    let i = pf.layers.iter().position(|l| !l.geometry.path.is_empty())?;
    let g = &pf.layers[i].geometry;
    let xy = |p: &Point| [p.x.value(), p.y.value()];
    let pts: Vec<[f64; 2]> = g
        .path
        .iter()
        .filter_map(|s| match s {
            Step::Node(n) => g.node(*n).map(xy),
            Step::Travel => None,
        })
        .collect();
    let first = *pts.first()?;
    let lp = skirt_loop(&pts, distance);
    let start = (0..lp.len()).min_by(|&a, &b| {
        let d = |k: usize| (lp[k][0] - first[0]).hypot(lp[k][1] - first[1]);
        d(a).total_cmp(&d(b))
    })?;
    let base = g.nodes.len() as u32;
    let mut nodes = g.nodes.clone();
    for p in &lp {
        nodes.push(Some(Point {
            x: Coord::from_f64(p[0], 3)?,
            y: Coord::from_f64(p[1], 3)?,
        }));
    }
    let k = lp.len();
    let mut path: Vec<Step> = (0..=k)
        .map(|j| Step::Node(base + ((start + j) % k) as u32))
        .collect();
    path.push(Step::Travel);
    path.extend_from_slice(&g.path);
    let mut out = pf.clone();
    out.layers[i].geometry = std::sync::Arc::new(Geometry { path, nodes });
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(a: f64) -> Bbox3 {
        Bbox3 {
            min: [0.0; 3],
            max: [a; 3],
        }
    }

    #[test]
    fn centred_by_default_and_offset_moves_the_min_corner() {
        let s = PrintSettings::default();
        let p = place(&cube(30.0), &s, None).unwrap();
        assert_eq!(p.shift, [95.0, 95.0]);
        assert_eq!((p.min, p.max), ([95.0, 95.0], [125.0, 125.0]));
        let p = place(&cube(30.0), &s, Some([10.0, 50.0])).unwrap();
        assert_eq!((p.min, p.max), ([10.0, 50.0], [40.0, 80.0]));
        let b = Bbox3 {
            min: [-5.0, 2.0, 0.0],
            max: [5.0, 4.0, 1.0],
        };
        assert_eq!(place(&b, &s, None).unwrap().shift, [110.0, 107.0]);
    }

    #[test]
    fn refusals() {
        let s = PrintSettings::default();
        let e = place(&cube(300.0), &s, None).unwrap_err().to_string();
        assert_eq!(e, "the part is 300 mm tall and does not fit under the printer's Z height of 250 mm (--max-z)");
        let s2 = PrintSettings {
            max_z: 400.0,
            ..s.clone()
        };
        let e = place(&cube(300.0), &s2, None).unwrap_err().to_string();
        assert_eq!(
            e,
            "the part is 300 x 300 mm (X x Y) and does not fit the 220 x 220 mm bed (--bed)"
        );
        let e = place(&cube(30.0), &s, Some([200.0, -1.0]))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "the part, 30 x 30 mm at --offset 200,-1, spans X 200 to 230 and Y -1 to 29 mm, outside the 220 x 220 mm bed (--bed)");
        // exactly the bed: fits
        assert!(place(&cube(220.0), &s, None).is_ok());
        assert!(place(&cube(30.0), &s, Some([190.0, 190.0])).is_ok());
    }

    #[test]
    fn prime_line_clearance() {
        let s = PrintSettings::default();
        let centred = place(&cube(30.0), &s, None).unwrap();
        assert!(check_prime_line(&centred, &s).is_ok());
        let corner = place(&cube(30.0), &s, Some([0.0, 0.0])).unwrap();
        let e = check_prime_line(&corner, &s).unwrap_err().to_string();
        assert!(e.contains("prime line") && e.contains("--no-prime"), "{e}");
        // clear of it: 5.4 + 0.45 + 2 = 7.85 (to the line edges: half a line width either side)
        let above = place(&cube(30.0), &s, Some([0.0, 7.9])).unwrap();
        assert!(check_prime_line(&above, &s).is_ok());
        let right = place(&cube(30.0), &s, Some([112.5, 0.0])).unwrap();
        assert!(check_prime_line(&right, &s).is_ok());
    }

    #[test]
    fn skirt_goes_round_the_first_layer_at_its_distance() {
        let sq = [
            [0.0, 0.0],
            [30.0, 0.0],
            [30.0, 30.0],
            [0.0, 30.0],
            [15.0, 15.0],
            [10.0, 0.0],
        ];
        assert_eq!(
            convex_hull(&sq),
            vec![[0.0, 0.0], [30.0, 0.0], [30.0, 30.0], [0.0, 30.0]]
        );
        let lp = skirt_loop(&sq, 3.0);
        // 4 quarter arcs of 6 steps (7 points each)
        assert_eq!(lp.len(), 28);
        for p in &lp {
            let dx = (p[0] - 15.0).abs() - 15.0;
            let dy = (p[1] - 15.0).abs() - 15.0;
            let d = dx.max(0.0).hypot(dy.max(0.0));
            assert!(
                (d - 3.0).abs() < 1e-9 || (dx.max(dy) - 3.0).abs() < 1e-9,
                "{p:?}"
            );
            assert!(d <= 3.0 + 1e-9);
        }
        assert_eq!(skirt_loop(&[[1.0, 1.0]], 2.0).len(), 24);
        assert_eq!(skirt_loop(&[[0.0, 0.0], [5.0, 0.0]], 2.0).len(), 2 * 13);
        // into a plan: printed first, then a travel to the part
        let pf = PathFile::read(b"0 1 2 3 0\n\n", b"0,0 30,0 30,30 0,30 0.2\n0.4\n").unwrap();
        let sk = with_skirt(&pf, 3.0).unwrap();
        let path = sk.layers[0].path();
        assert_eq!(path.len(), 28 + 1 + 1 + 5);
        assert_eq!(path[0], path[28]);
        assert_eq!(path[29], gcz_paths::Step::Travel);
        assert_eq!(&path[30..], pf.layers[0].path());
        assert_eq!(sk.layers[1], pf.layers[1]);
        let g = String::from_utf8(
            write_gcode(
                &pf,
                &PrintSettings::default(),
                [95.0, 95.0],
                Some(3.0),
                None,
            )
            .unwrap(),
        )
        .unwrap();
        assert!(g.contains("G1 X92.000 Y95.000 E"), "{g}");
    }

    #[test]
    fn a_skirt_off_the_bed_or_near_the_prime_line_is_refused() {
        let s = PrintSettings::default();
        let p = place(&cube(30.0), &s, Some([1.0, 100.0])).unwrap();
        let e = check_skirt(&p, &s, 3.0, true).unwrap_err().to_string();
        assert_eq!(e, "the skirt 3 mm around the part, X -2 to 34 and Y 97 to 133 mm, is not on the 220 x 220 mm bed (--bed): place the part with --offset or leave the skirt out with --no-skirt");
        let p = place(&cube(30.0), &s, Some([5.0, 9.0])).unwrap();
        assert!(check_prime_line(&p, &s).is_ok());
        let e = check_skirt(&p, &s, 3.0, true).unwrap_err().to_string();
        assert!(e.ends_with("comes within 2 mm of the prime line: place the part with --offset or leave the skirt out with --no-skirt"), "{e}");
        assert!(check_skirt(&p, &s, 3.0, false).is_ok());
        let p = place(&cube(30.0), &s, None).unwrap();
        assert!(check_skirt(&p, &s, 3.0, true).is_ok());
    }
}
