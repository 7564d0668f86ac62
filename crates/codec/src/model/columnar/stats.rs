//! Per-letter statistics of a block's numbers, from which the encoder
//! chooses each letter's number format (the one that writes back the most
//! numbers exactly).

use super::*;

/// Per-letter statistics for choosing the block's number formats.
#[derive(Clone, Default)]
pub(super) struct FmtStats {
    /// [decimals][trailing zero][int-zero class: 0 = int part non-zero or no fraction, 1 = `.5`, 2 = `0.5`]
    pub(super) bins: [[[u32; 3]; 2]; 13],
    pub(super) any: bool,
}

impl FmtStats {
    pub(super) fn add(&mut self, n: &Number) {
        if n.plus || n.leading_zeros > 0 || n.trailing_dot || n.decimals > MAX_DECIMALS {
            return;
        }
        let d = n.decimals as usize;
        let tz = usize::from(d > 0 && n.mantissa.is_multiple_of(10));
        let iz = if d > 0 && n.mantissa < POW10[d] {
            if n.no_int_digit {
                1
            } else {
                2
            }
        } else {
            0
        };
        self.bins[d][tz][iz] += 1;
        self.any = true;
    }

    pub(super) fn count(&self, f: NumFmt) -> u64 {
        let mut c = 0u64;
        for d in 0..=MAX_DECIMALS as usize {
            for tz in 0..2 {
                for iz in 0..3 {
                    let n = u64::from(self.bins[d][tz][iz]);
                    if n == 0 {
                        continue;
                    }
                    let dec_ok = if f.fixed {
                        d == f.decimals as usize
                    } else {
                        d <= f.decimals as usize && tz == 0
                    };
                    let iz_ok = match iz {
                        1 => f.omit_zero,
                        2 => !f.omit_zero,
                        _ => true,
                    };
                    if dec_ok && iz_ok {
                        c += n;
                    }
                }
            }
        }
        c
    }

    pub(super) fn best(&self) -> NumFmt {
        let mut best = NumFmt::default();
        let mut best_c = 0;
        for d in 0..=MAX_DECIMALS {
            for fixed in [false, true] {
                for omit_zero in [false, true] {
                    let f = NumFmt {
                        decimals: d,
                        fixed,
                        omit_zero,
                    };
                    let c = self.count(f);
                    if c > best_c {
                        best_c = c;
                        best = f;
                    }
                }
            }
        }
        best
    }
}
