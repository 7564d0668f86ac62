//! Number formats: how a letter's numbers are written (decimals, fixed,
//! omitted zero), writing a fixed-point value back as text, and the
//! fixed-point value of a parsed number.

use super::*;

/// Most fraction digits a format may have.
pub const MAX_DECIMALS: u8 = 12;

/// How the numbers of one letter are written in a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NumFmt {
    /// Fixed-point decimals: values are integers in units of 10^-decimals.
    pub decimals: u8,
    /// Always exactly `decimals` fraction digits (`%.3f`); otherwise
    /// trailing zeros and a bare `.` are dropped.
    pub fixed: bool,
    /// `|v| < 1` is written without the integer `0` (`.5`, `-.25`).
    pub omit_zero: bool,
}

/// 10^0..=10^18 (gcz-gcode's table; the formats' decimals are at most 12,
/// and digit counts stop at 19).
pub(super) const POW10: &[u64] = gcz_gcode::POW10.split_at(19).0;

#[inline]
pub(super) fn write_u64(out: &mut Vec<u8>, mut v: u64) {
    let mut buf = [0u8; 20];
    let mut i = 20;
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend_from_slice(&buf[i..]);
}

/// `(a / 10^d, a % 10^d)` for `d <= MAX_DECIMALS`, each arm dividing by a
/// constant (a multiplication, not a hardware division: this runs once per
/// decoded number).
#[inline(always)]
pub(super) fn divmod_pow10(a: u64, d: u8) -> (u64, u64) {
    macro_rules! arms {
        ($($d:literal)*) => {
            match d {
                $($d => (a / POW10[$d], a % POW10[$d]),)*
                _ => {
                    let p = POW10[(d as usize).min(POW10.len() - 1)];
                    (a / p, a % p)
                }
            }
        };
    }
    arms!(0 1 2 3 4 5 6 7 8 9 10 11 12)
}

/// Writes `v / 10^decimals` in format `f`.
#[inline(always)]
pub fn write_num(out: &mut Vec<u8>, v: i64, f: NumFmt) {
    // One fixed-size copy per number (sign, at most 19 integer digits,
    // point, at most MAX_DECIMALS digits fit in 40 bytes).
    let mut buf = [0u8; 40];
    let mut n = 0;
    if v < 0 {
        buf[0] = b'-';
        n = 1;
    }
    let a = v.unsigned_abs();
    let (ip, mut fp) = divmod_pow10(a, f.decimals);
    let mut nd = f.decimals as usize;
    if !f.fixed {
        while nd > 0 && fp.is_multiple_of(10) {
            fp /= 10;
            nd -= 1;
        }
    }
    if ip != 0 || nd == 0 || !f.omit_zero {
        let mut k = 1;
        while k < POW10.len() && ip >= POW10[k] {
            k += 1;
        }
        let mut x = ip;
        for d in buf[n..n + k].iter_mut().rev() {
            *d = b'0' + (x % 10) as u8;
            x /= 10;
        }
        n += k;
    }
    if nd > 0 {
        buf[n] = b'.';
        n += 1;
        let mut x = fp;
        for d in buf[n..n + nd].iter_mut().rev() {
            *d = b'0' + (x % 10) as u8;
            x /= 10;
        }
        n += nd;
    }
    let len = out.len();
    out.extend_from_slice(&buf);
    out.truncate(len + n);
}

/// `x.round() as i64` (half away from zero, saturating, NaN -> 0) without
/// the libm call.
#[inline(always)]
pub(super) fn round_i64(x: f64) -> i64 {
    let t = x as i64;
    if x.abs() < 4_503_599_627_370_496.0 {
        // Below 2^52 both `t` and `x - t` are exact.
        let f = x - t as f64;
        if f >= 0.5 {
            t + 1
        } else if f <= -0.5 {
            t - 1
        } else {
            t
        }
    } else {
        // Integral, infinite or NaN: truncation is rounding.
        t
    }
}

/// The fixed-point value of `n` at `decimals`, if representable.
#[inline]
pub(super) fn scaled(n: &Number, decimals: u8) -> Option<i64> {
    if n.decimals > decimals {
        return None;
    }
    let m = n
        .mantissa
        .checked_mul(POW10[(decimals - n.decimals) as usize])?;
    let m = i64::try_from(m).ok()?;
    Some(if n.negative { -m } else { m })
}

#[inline]
pub(super) fn letter_index(l: u8) -> Option<usize> {
    let u = l.to_ascii_uppercase();
    u.is_ascii_uppercase().then(|| (u - b'A') as usize)
}
