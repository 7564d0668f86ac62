//! Numbers that remember their exact text.

use alloc::vec::Vec;

/// A decimal number as written in G-code, e.g. `-0.0421`, `+5`, `007`, `-.5`, `5.`.
///
/// The value is `(-1)^negative * mantissa / 10^decimals`; the format flags
/// record everything else needed to write the text back byte for byte
/// ([`Number::write`] after [`Number::parse`] is the identity on the consumed
/// bytes). G-code has no exponent notation (`X1E5` is two words), so an `e`
/// simply ends the number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Number {
    /// All digits (integer and fraction part) as one integer; `12.50` -> 1250.
    pub mantissa: u64,
    /// Number of digits after the `.`; `12.50` -> 2.
    pub decimals: u8,
    /// A `-` sign was written (so `-0` and `-0.0` keep their sign).
    pub negative: bool,
    /// A `+` sign was written.
    pub plus: bool,
    /// Extra leading zeros of the integer part beyond the canonical one:
    /// `007` -> 2, `00.5` -> 1, `0.5` -> 0.
    pub leading_zeros: u8,
    /// No integer digit was written: `.5`, `-.25`.
    pub no_int_digit: bool,
    /// A `.` with no fraction digit: `5.`.
    pub trailing_dot: bool,
}

/// The powers of ten that fit a `u64` (10^0..=10^19): the one table every
/// gcz number writer and model divides by.
pub const POW10: [u64; 20] = {
    let mut t = [1u64; 20];
    let mut i = 1;
    while i < 20 {
        t[i] = t[i - 1] * 10;
        i += 1;
    }
    t
};

/// Exact powers of ten in f64 (10^0..=10^22).
const POW10_F: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

#[inline]
fn pow10_u64(n: u32) -> Option<u64> {
    10u64.checked_pow(n)
}

impl Number {
    /// A plain number (`is_plain()`): value `(-1)^negative * mantissa / 10^decimals`.
    pub fn new(negative: bool, mantissa: u64, decimals: u8) -> Number {
        Number {
            mantissa,
            decimals,
            negative,
            ..Number::default()
        }
    }

    /// The plain number whose value is `value / 10^decimals`, e.g.
    /// `from_scaled(-1250, 3)` writes `-1.250`.
    pub fn from_scaled(value: i64, decimals: u8) -> Number {
        Number::new(value < 0, value.unsigned_abs(), decimals)
    }

    /// Parse a number at the start of `text`: `[+-]? digits* ('.' digits*)?`
    /// with at least one digit. Returns the number and the bytes consumed.
    ///
    /// Returns `None` when there is no number, or one it cannot reproduce
    /// exactly: more significant digits than fit a `u64` (19 always fit),
    /// more than 255 fraction digits or extra leading zeros.
    #[inline]
    pub fn parse(text: &[u8]) -> Option<(Number, usize)> {
        let mut n = Number::default();
        let mut i = 0;
        match text.first() {
            Some(b'-') => {
                n.negative = true;
                i = 1;
            }
            Some(b'+') => {
                n.plus = true;
                i = 1;
            }
            _ => {}
        }
        // integer part
        let int_start = i;
        let mut zeros = 0usize; // leading zeros of the integer part
        while i < text.len() && text[i] == b'0' {
            i += 1;
            zeros += 1;
        }
        let mut m: u64 = 0;
        let sig_start = i;
        while i < text.len() && text[i].is_ascii_digit() {
            i += 1;
        }
        let int_digits = i - int_start;
        if i - sig_start > 19 {
            // might still fit, do it the checked way
            for &d in &text[sig_start..i] {
                m = m.checked_mul(10)?.checked_add(u64::from(d - b'0'))?;
            }
        } else {
            for &d in &text[sig_start..i] {
                m = m * 10 + u64::from(d - b'0');
            }
        }
        if int_digits > 0 && i == sig_start {
            // all zeros: canonical integer part is a single "0"
            zeros -= 1;
        }
        n.leading_zeros = u8::try_from(zeros).ok()?;
        let mut frac_digits = 0usize;
        if i < text.len() && text[i] == b'.' {
            i += 1;
            let fs = i;
            while i < text.len() && text[i].is_ascii_digit() {
                m = m.checked_mul(10)?.checked_add(u64::from(text[i] - b'0'))?;
                i += 1;
            }
            frac_digits = i - fs;
            if frac_digits == 0 {
                if int_digits == 0 {
                    return None; // "." or "-."
                }
                n.trailing_dot = true;
            }
            if int_digits == 0 {
                n.no_int_digit = true;
            }
        } else if int_digits == 0 {
            return None;
        }
        n.decimals = u8::try_from(frac_digits).ok()?;
        n.mantissa = m;
        Some((n, i))
    }

    /// Append the exact text of this number to `out`.
    ///
    /// For a [`Number`] built by hand with inconsistent flags (e.g.
    /// `no_int_digit` with a non-zero integer part) the integer digits are
    /// written anyway, so the value is never lost.
    pub fn write(&self, out: &mut Vec<u8>) {
        if self.negative {
            out.push(b'-');
        } else if self.plus {
            out.push(b'+');
        }
        let mut digits = [0u8; 20];
        let mut len = 0;
        let mut m = self.mantissa;
        loop {
            digits[len] = b'0' + (m % 10) as u8;
            len += 1;
            m /= 10;
            if m == 0 {
                break;
            }
        }
        // digits[..len] is reversed; conceptually zero-padded to decimals + 1 digits
        let dec = self.decimals as usize;
        let total = len.max(dec + 1);
        let digit = |k: usize| -> u8 {
            // k-th most significant of `total` digits
            let r = total - 1 - k;
            if r < len {
                digits[r]
            } else {
                b'0'
            }
        };
        let int_len = total - dec;
        let int_is_zero = (0..int_len).all(|k| digit(k) == b'0');
        if !(self.no_int_digit && int_is_zero && self.leading_zeros == 0) {
            out.resize(out.len() + self.leading_zeros as usize, b'0');
            out.extend((0..int_len).map(digit));
        }
        if dec > 0 {
            out.push(b'.');
            out.extend((int_len..total).map(digit));
        } else if self.trailing_dot {
            out.push(b'.');
        }
    }

    /// The text as a new vector (convenience for tests and messages).
    pub fn to_vec(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(24);
        self.write(&mut v);
        v
    }

    /// The value as `f64` (correctly rounded for up to 15 significant digits
    /// and 22 decimals, which covers all practical G-code).
    #[inline]
    pub fn value(&self) -> f64 {
        let v = if self.mantissa < (1u64 << 53) && (self.decimals as usize) < POW10_F.len() {
            self.mantissa as f64 / POW10_F[self.decimals as usize]
        } else {
            let mut s = Vec::with_capacity(48);
            Number {
                negative: false,
                plus: false,
                ..*self
            }
            .write(&mut s);
            core::str::from_utf8(&s)
                .ok()
                .and_then(|s| s.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        if self.negative {
            -v
        } else {
            v
        }
    }

    /// The signed integer `value * 10^decimals`, if it is exact and fits an
    /// `i64`: `Number::parse(b"1.25")` scaled to 3 decimals is `Some(1250)`, to
    /// 1 decimal `None`.
    #[inline]
    pub fn scaled(&self, decimals: u8) -> Option<i64> {
        let m = if decimals >= self.decimals {
            self.mantissa
                .checked_mul(pow10_u64(u32::from(decimals - self.decimals))?)?
        } else {
            let p = pow10_u64(u32::from(self.decimals - decimals))?;
            if !self.mantissa.is_multiple_of(p) {
                return None;
            }
            self.mantissa / p
        };
        let v = i64::try_from(m).ok()?;
        Some(if self.negative { -v } else { v })
    }

    /// The value as an integer if it has no fraction (`G1`, `G01`, `M117`, `T0`, `G1.0`).
    #[inline]
    pub fn as_int(&self) -> Option<i64> {
        self.scaled(0)
    }

    /// True when the text is fully given by `(negative, mantissa, decimals)`:
    /// no `+`, no extra leading zeros, an integer digit, no trailing dot.
    #[inline]
    pub fn is_plain(&self) -> bool {
        !self.plus && self.leading_zeros == 0 && !self.no_int_digit && !self.trailing_dot
    }
}

impl core::fmt::Display for Number {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let v = self.to_vec();
        // only ASCII digits, signs and '.'
        f.write_str(core::str::from_utf8(&v).map_err(|_| core::fmt::Error)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p(s: &str) -> (Number, usize) {
        Number::parse(s.as_bytes()).unwrap_or_else(|| panic!("no number in {s:?}"))
    }

    #[test]
    fn examples() {
        let (n, c) = p("10.5 Y");
        assert_eq!((n.mantissa, n.decimals, n.negative, c), (105, 1, false, 4));
        assert!(n.is_plain());
        let (n, c) = p("-.2");
        assert_eq!(
            (n.mantissa, n.decimals, n.negative, n.no_int_digit, c),
            (2, 1, true, true, 3)
        );
        assert!(!n.is_plain());
        assert_eq!(n.value(), -0.2);
        let (n, _) = p("0.0421");
        assert_eq!((n.mantissa, n.decimals, n.leading_zeros), (421, 4, 0));
        assert!(n.is_plain());
        let (n, c) = p("007X");
        assert_eq!((n.mantissa, n.leading_zeros, c), (7, 2, 3));
        let (n, _) = p("000");
        assert_eq!((n.mantissa, n.leading_zeros), (0, 2));
        let (n, c) = p("5.e");
        assert_eq!((n.mantissa, n.trailing_dot, c), (5, true, 2));
        let (n, _) = p("+3");
        assert!(n.plus && !n.is_plain());
        let (n, _) = p("-0");
        assert!(n.negative && n.is_plain());
        assert_eq!(n.to_vec(), b"-0");
        let (n, _) = p("1800");
        assert_eq!(n.as_int(), Some(1800));
        assert_eq!(p("1.25").0.scaled(3), Some(1250));
        assert_eq!(p("1.25").0.scaled(1), None);
        assert_eq!(p("-1.20").0.scaled(1), Some(-12));
        assert_eq!(
            p("9999999999999999999").0.mantissa,
            9_999_999_999_999_999_999
        );
        assert_eq!(p("9999999999999999999").0.scaled(1), None);
        for bad in [
            "",
            "-",
            "+",
            ".",
            "-.",
            "+-1",
            "x1",
            "99999999999999999999",
            "1.99999999999999999999",
        ] {
            assert!(Number::parse(bad.as_bytes()).is_none(), "{bad}");
        }
        assert_eq!(Number::from_scaled(-1250, 3).to_vec(), b"-1.250");
        assert_eq!(Number::from_scaled(5, 3).to_vec(), b"0.005");
        assert_eq!(Number::new(false, 0, 0).to_vec(), b"0");
        assert_eq!(p("123456.789012").0.value(), 123456.789012);
    }

    #[test]
    fn round_trip_examples() {
        for s in [
            "0",
            "-0",
            "0.0",
            "-0.000",
            ".0",
            "00.05",
            "0.05",
            "+.5",
            "5.",
            "-5.",
            "+0.",
            "0012.3400",
            "18446744073709551615",
            "1.8446744073709551615",
            ".0000000000000000000000000001",
        ] {
            let (n, c) = p(s);
            assert_eq!(c, s.len(), "{s}");
            assert_eq!(n.to_vec(), s.as_bytes(), "{s}");
        }
    }

    proptest! {
        #[test]
        fn write_parse_identity(t in proptest::collection::vec(prop_oneof![
            Just(b'0'), Just(b'1'), Just(b'9'), Just(b'.'), Just(b'-'), Just(b'+'), Just(b'5'), Just(b'X'), any::<u8>()], 0..30)) {
            if let Some((n, c)) = Number::parse(&t) {
                prop_assert!(c > 0 && c <= t.len());
                prop_assert_eq!(n.to_vec(), t[..c].to_vec());
                // reparse of the written text gives the same number
                prop_assert_eq!(Number::parse(&t[..c]), Some((n, c)));
            }
        }

        #[test]
        fn value_matches_std(neg in any::<bool>(), int in 0u64..1_000_000, frac in 0u64..100_000, dec in 0u8..6) {
            let s = if dec == 0 { format!("{}{}", if neg {"-"} else {""}, int) }
                    else { format!("{}{}.{:0w$}", if neg {"-"} else {""}, int, frac % 10u64.pow(dec as u32), w = dec as usize) };
            let (n, c) = Number::parse(s.as_bytes()).unwrap();
            prop_assert_eq!(c, s.len());
            prop_assert_eq!(n.value(), s.parse::<f64>().unwrap());
            prop_assert!(n.is_plain());
            let sc = n.scaled(dec).unwrap();
            prop_assert_eq!(Number::from_scaled(sc, dec).value(), n.value());
            if !(neg && sc == 0) {
                prop_assert_eq!(Number::from_scaled(sc, dec).to_vec(), s.as_bytes().to_vec());
            }
        }
    }
}
