//! Numbers as text, fast: the shortest round-trip decimal of an `f64` in the layout of Rust's
//! `Display` (`{}`), at the speed of [`zmij`] (about five times `Display`'s, measured on a
//! million uniform values in `[-0.5, 1.5)`: 59 against 318 ns each).
//!
//! The output files (CSV) are written through [`write_f64`]: most of the time a run spent
//! writing them was spent formatting floats. `Display` never uses an exponent (`1e-7` is
//! `0.0000001`, `1e21` is `1000000000000000000000`), writes integers without a fraction (`1`,
//! `-0`) and non-finite values as `NaN`, `inf`, `-inf`; [`zmij`] writes shortest digits with a
//! `.0` or an exponent, so its text is rearranged here into `Display`'s layout.
//!
//! The digits are `Display`'s too, except in an exact tie: when the value lies exactly halfway
//! between the two nearest shortest decimals (`216117737111.828125`: `…82812` and `…82813`
//! both read back to it), the two break it differently (there `Display` writes `…82813` and
//! [`zmij`] the even `…82812`). Either reads back to the same `f64`, so a file is as exact
//! either way; the tests check that every difference from `Display` is such a tie.

use std::fmt::{self, Write};

/// Writes `value` into `out` exactly as `write!(out, "{value}")` would.
pub fn write_f64(out: &mut impl Write, value: f64) -> fmt::Result {
    if !value.is_finite() {
        return out.write_str(if value.is_nan() {
            "NaN"
        } else if value > 0.0 {
            "inf"
        } else {
            "-inf"
        });
    }
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(value);
    // A byte scan of the ≤ 24 bytes: `split_once('e')` went through the general pattern
    // searcher, two thirds of the digits' own cost in a profile of the passage run.
    let Some(e) = text.bytes().position(|b| b == b'e') else {
        // Positional already: `Display` drops the fraction of an integer.
        return out.write_str(text.strip_suffix(".0").unwrap_or(text));
    };
    let (mantissa, exponent) = (&text[..e], &text[e + 1..]);
    // `d.ddd` times ten to `exponent`: the digits, and where the point goes among them.
    let (negative, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => (true, m),
        None => (false, mantissa),
    };
    let (whole, fraction) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let exponent: i64 = match exponent.strip_prefix('+').unwrap_or(exponent).parse() {
        Ok(e) => e,
        // zmij always writes a decimal exponent; `Display` is the fallback all the same.
        Err(_) => return write!(out, "{value}"),
    };
    let point = i64::try_from(whole.len()).unwrap_or(i64::MAX) + exponent;
    let mut laid_out = Positional::default();
    if laid_out.lay_out(negative, whole, fraction, point) {
        // One write of the whole number: a sink that is a buffered file pays per call.
        return out.write_str(laid_out.as_str());
    }
    // Longer than the buffer (a magnitude under 1e-40 or over 1e40): piece by piece.
    let digits = whole.len() + fraction.len();
    if negative {
        out.write_char('-')?;
    }
    let all = || whole.chars().chain(fraction.chars());
    if point <= 0 {
        out.write_str("0.")?;
        zeros(out, point.unsigned_abs())?;
        for c in all() {
            out.write_char(c)?;
        }
    } else if point as u64 >= digits as u64 {
        for c in all() {
            out.write_char(c)?;
        }
        zeros(out, point as u64 - digits as u64)?;
    } else {
        let point = point as usize;
        for (i, c) in all().enumerate() {
            if i == point {
                out.write_char('.')?;
            }
            out.write_char(c)?;
        }
    }
    Ok(())
}

/// Bytes of [`Positional`]'s buffer: a sign, `0.`, 40 zeros and 17 digits fit.
const POSITIONAL_BYTES: usize = 64;

/// A number's positional text, laid out on the stack.
struct Positional {
    bytes: [u8; POSITIONAL_BYTES],
    len: usize,
}

impl Default for Positional {
    fn default() -> Positional {
        Positional {
            bytes: [0; POSITIONAL_BYTES],
            len: 0,
        }
    }
}

impl Positional {
    /// Appends `more`; false (and nothing appended) when it does not fit.
    fn push(&mut self, more: &[u8]) -> bool {
        let end = self.len + more.len();
        match self.bytes.get_mut(self.len..end) {
            Some(room) => {
                room.copy_from_slice(more);
                self.len = end;
                true
            }
            None => false,
        }
    }

    /// Appends `n` zeros; false when they do not fit.
    fn push_zeros(&mut self, n: u64) -> bool {
        usize::try_from(n)
            .ok()
            .and_then(|n| ZEROS.as_bytes().get(..n))
            .is_some_and(|z| self.push(z))
    }

    /// `Display`'s layout of the digits `whole` and `fraction` (`d.ddd` as zmij writes them)
    /// with the decimal point after the `point`-th digit (before the first when `point` ≤ 0);
    /// false when the text does not fit.
    fn lay_out(&mut self, negative: bool, whole: &str, fraction: &str, point: i64) -> bool {
        let digits = whole.len() + fraction.len();
        let (whole, fraction) = (whole.as_bytes(), fraction.as_bytes());
        (!negative || self.push(b"-"))
            && if point <= 0 {
                self.push(b"0.")
                    && self.push_zeros(point.unsigned_abs())
                    && self.push(whole)
                    && self.push(fraction)
            } else if point as u64 >= digits as u64 {
                self.push(whole)
                    && self.push(fraction)
                    && self.push_zeros(point as u64 - digits as u64)
            } else {
                let start = self.len;
                self.push(whole) && self.push(fraction) && self.insert_point(start + point as usize)
            }
    }

    /// Inserts `.` before byte `at` (at most the length); false when it does not fit.
    fn insert_point(&mut self, at: usize) -> bool {
        if at > self.len || self.len >= POSITIONAL_BYTES {
            return false;
        }
        self.bytes.copy_within(at..self.len, at + 1);
        match self.bytes.get_mut(at) {
            Some(b) => *b = b'.',
            None => return false,
        }
        self.len += 1;
        true
    }

    /// The text laid out (ASCII).
    fn as_str(&self) -> &str {
        std::str::from_utf8(self.bytes.get(..self.len).unwrap_or_default()).unwrap_or_default()
    }
}

/// 64 zeros, the run [`zeros`] writes at a time and [`Positional::push_zeros`] copies from.
const ZEROS: &str = "0000000000000000000000000000000000000000000000000000000000000000";

/// `n` zeros.
fn zeros(out: &mut impl Write, mut n: u64) -> fmt::Result {
    while n > 0 {
        let take = n.min(ZEROS.len() as u64);
        out.write_str(&ZEROS[..take as usize])?;
        n -= take;
    }
    Ok(())
}

/// An `f64` that displays through [`write_f64`]: `write!(out, "{},{}", Shortest(a), Shortest(b))`
/// writes what `write!(out, "{a},{b}")` writes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shortest(pub f64);

impl fmt::Display for Shortest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_f64(f, self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn shortest(v: f64) -> String {
        let mut s = String::new();
        write_f64(&mut s, v).unwrap();
        s
    }

    /// `write_f64(v)` is `Display`'s text, or differs from it only as a tie can: the same
    /// length, the last digit one apart, both reading back to `v`.
    fn as_display(v: f64) -> Result<(), String> {
        let (ours, std) = (shortest(v), format!("{v}"));
        if ours == std {
            return Ok(());
        }
        let last = |s: &str| s.bytes().last().map_or(0, |b| b.wrapping_sub(b'0'));
        let tie = ours.len() == std.len()
            && ours[..ours.len() - 1] == std[..std.len() - 1]
            && last(&ours).abs_diff(last(&std)) == 1
            && ours.parse::<f64>().map(f64::to_bits) == Ok(v.to_bits())
            && std.parse::<f64>().map(f64::to_bits) == Ok(v.to_bits());
        if tie {
            Ok(())
        } else {
            Err(format!("{v:e}: {ours} where Display writes {std}"))
        }
    }

    #[test]
    fn writes_what_display_writes_at_the_edges() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1e-7,
            1.234e-5,
            1e15,
            1e16,
            1e17,
            1e21,
            123456789012345680000.0,
            5e-324,
            -5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            1.5e300,
            12345.678,
            0.001,
            1e-4,
            100.0,
            2.5e-3,
            9007199254740993.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(shortest(v), format!("{v}"), "{v:e}");
            assert_eq!(format!("{}", Shortest(v)), format!("{v}"), "{v:e}");
        }
        // The tie found by the property test below.
        let tie = 216117.73711182812 * 10f64.powi(6);
        assert_eq!(
            format!("{tie:.6}"),
            "216117737111.828125",
            "exactly halfway"
        );
        assert_eq!(format!("{tie}"), "216117737111.82813");
        assert_eq!(shortest(tie), "216117737111.82812");
        assert_eq!(as_display(tie), Ok(()));
    }

    proptest! {
        /// Any bit pattern: NaNs, subnormals, huge and tiny values.
        #[test]
        fn writes_what_display_writes_for_any_bits(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assert_eq!(as_display(v), Ok(()));
        }

        /// The values the outputs hold: moderate magnitudes with few or many digits.
        #[test]
        fn writes_what_display_writes_for_output_values(
            v in -1e6f64..1e6,
            scale in -12i32..12,
        ) {
            let v = v * 10f64.powi(scale);
            prop_assert_eq!(as_display(v), Ok(()));
        }

        /// Magnitudes whose text fits the stack buffer and those just past it (a sign, `0.`
        /// or not, up to 17 digits and the zeros of the exponent), both signs.
        #[test]
        fn writes_what_display_writes_either_side_of_the_buffer(
            v in 1.0f64..10.0,
            digits in 0i32..17,
            scale in -70i32..70,
            negative in any::<bool>(),
        ) {
            let v = (v * 10f64.powi(digits)).round() / 10f64.powi(digits);
            let v = if negative { -v } else { v } * 10f64.powi(scale);
            prop_assert_eq!(as_display(v), Ok(()));
        }
    }

    #[test]
    fn long_numbers_fall_back_to_writing_piece_by_piece() {
        // 62 bytes fit the buffer; 65 do not.
        for v in [
            -1.234_567_890_123_456_7e-43,
            1.234_567_890_123_456_7e-46,
            -1.234_567_890_123_456_7e-46,
            1.234_567_890_123_456_7e-47,
            1e63,
            1e64,
            -1e64,
            1.234_567_890_123_456_7e62,
        ] {
            assert_eq!(shortest(v), format!("{v}"), "{v:e}");
        }
        assert_eq!(shortest(-1.234_567_890_123_456_7e-43).len(), 62);
        assert_eq!(shortest(1.234_567_890_123_456_7e-47).len(), 65);
    }
}
