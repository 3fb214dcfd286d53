//! Numbers in messages for people: [`num`] prints `1e308` rather than 309 digits and `60`
//! rather than `59.99999999999999`. Only for text a person reads (errors, echoes of values);
//! files and JSON keep full precision.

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
    if plain && digits > 0 && (value.contains('.') || digits > 15) {
        if let Ok(x) = value.parse::<f64>() {
            return num(x);
        }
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

#[cfg(test)]
mod tests {
    use super::{echo, num};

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
}
