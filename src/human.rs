//! Numbers in messages for people: [`num`] prints `1e308` rather than 309 digits and `60`
//! rather than `59.99999999999999`; [`short`], [`count`] and [`bytes`] print the estimates of
//! refused work. Only for text a person reads (errors, echoes of values); files and JSON keep
//! full precision. A leaf: it imports nothing from the crate.

use std::fmt;

/// `x` rounded to 12 significant digits (hiding the last bits of rounding error), printed in
/// plain notation for magnitudes in [1e-4, 1e15) and in exponent notation otherwise.
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "NaN".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    // Round-trip through 12 significant digits; parsing a string we just formatted cannot fail.
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    let magnitude = rounded.abs();
    if (1e-4..1e15).contains(&magnitude) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// A value echoed in an error message, as text: a plain decimal number as `f64`'s `Display`
/// prints it (`59.99999999999999`, or 309 digits for `1e308`) is re-printed with [`num`];
/// anything else (names, lists, short integers) is returned unchanged. Applied where every
/// file error is built, so no call site can forget it.
pub fn echo(value: &str) -> String {
    let plain = !value.is_empty()
        && value
            .chars()
            .all(|c| c.is_ascii_digit() || c == '-' || c == '.');
    let digits = value.chars().filter(char::is_ascii_digit).count();
    if plain
        && digits > 0
        && (value.contains('.') || digits > 15)
        && let Ok(x) = value.parse::<f64>()
    {
        return num(x);
    }
    value.to_string()
}

/// [`num`] as a `Display` value, for `format!` arguments and `impl Display` parameters.
#[derive(Debug, Clone, Copy)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&num(self.0))
    }
}

/// A value for people: up to six decimals with trailing zeros dropped (`1`, `0.1`,
/// `4.231226`), and scientific notation below 0.001 or from 10^15 on (`1e-7`, `1e308`).
pub fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-3..1e15).contains(&x.abs()) {
        return format!("{x:e}");
    }
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// A count for people: digits in groups of three up to 10^15, scientific beyond.
pub fn count(n: f64) -> String {
    if !n.is_finite() {
        return "more than 1e308".to_string();
    }
    if n >= 1e15 {
        return format!("{n:.3e}");
    }
    let digits = format!("{n:.0}");
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// A byte count for people (decimal units).
pub fn bytes(b: f64) -> String {
    if !b.is_finite() {
        return "more than 1e308 bytes".to_string();
    }
    if b >= 1e18 {
        return format!("{b:.3e} bytes");
    }
    let units = [
        (1e15, "PB"),
        (1e12, "TB"),
        (1e9, "GB"),
        (1e6, "MB"),
        (1e3, "kB"),
    ];
    for (scale, unit) in units {
        if b >= scale {
            return format!("{:.1} {unit}", b / scale);
        }
    }
    format!("{b:.0} bytes")
}

#[cfg(test)]
mod tests {
    use super::{bytes, count, echo, num, short};

    #[test]
    fn numbers_print_short_and_without_rounding_noise() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-1e308), "-1e308");
        assert_eq!(num(59.99999999999999), "60");
        assert_eq!(num(60.0_f64.to_radians().to_degrees()), "60");
        assert_eq!(num(0.1 + 0.2), "0.3");
        assert_eq!(num(-1.0), "-1");
        assert_eq!(num(1e-7), "1e-7");
        assert_eq!(num(0.0002), "0.0002");
        assert_eq!(num(123456.789), "123456.789");
        assert_eq!(num(5e-324), "5e-324");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
        assert_eq!(num(0.0), "0");
    }

    #[test]
    fn echoed_values_are_normalised_only_when_they_are_plain_numbers() {
        assert_eq!(echo(&1e308_f64.to_string()), "1e308");
        assert_eq!(echo("59.99999999999999"), "60");
        assert_eq!(echo("-0.5"), "-0.5");
        assert_eq!(echo("42"), "42");
        assert_eq!(echo("\"R1\""), "\"R1\"");
        assert_eq!(echo("[0, 0, 0]"), "[0, 0, 0]");
        assert_eq!(echo("1.2.3"), "1.2.3");
        assert_eq!(echo("-"), "-");
    }

    #[test]
    fn estimates_print_for_people() {
        assert_eq!(count(1_243_655_051.0), "1 243 655 051");
        assert_eq!(count(999.0), "999");
        assert_eq!(count(1e300), "1.000e300");
        assert_eq!(count(f64::INFINITY), "more than 1e308");
        assert_eq!(bytes(f64::INFINITY), "more than 1e308 bytes");
        assert_eq!(bytes(89.5e9), "89.5 GB");
        assert_eq!(bytes(512.0), "512 bytes");
        assert_eq!(short(0.09999999999999999), "0.1");
        assert_eq!(short(1.0), "1");
        assert_eq!(short(1e-7), "1e-7");
        assert_eq!(short(1e308), "1e308");
        assert_eq!(short(5e-324), "5e-324");
    }
}
