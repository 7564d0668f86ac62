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

use crate::solid::Bbox3;
use crate::PlanError;
use gcz_paths::{GcodeWriter, PathFile, PrintSettings};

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

fn mm(v: f64) -> String {
    let t = format!("{v:.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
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

/// The G-code of `pf` moved by `shift` (gcz-paths' generator, as `gcz
/// from-paths`, with `s`).
pub fn write_gcode(pf: &PathFile, s: &PrintSettings, shift: [f64; 2]) -> Result<Vec<u8>, String> {
    let w = GcodeWriter::new(s.clone()).map_err(|e| e.to_string())?;
    if shift == [0.0, 0.0] {
        return w.write(pf).map_err(|e| e.to_string());
    }
    let moved = pf
        .translated(shift[0], shift[1])
        .ok_or_else(|| "the placed plan has a coordinate that is not finite".to_string())?;
    w.write(&moved).map_err(|e| e.to_string())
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
}
