//! Every documented limit on work and memory in one list (each is defined beside the code it
//! guards), and how their estimates print. A refused input names its estimate, the limit and
//! the flag that raises it; nothing here allocates or decides.

pub use crate::cspace::{BYTES_PER_NODE, BYTES_PER_UNIT, DEFAULT_MAX_NODES, MAX_PLAN_TICKS};
pub use crate::scene::{
    MAX_ANGLE_DEG, MAX_ARMS, MAX_LENGTH_MM, MAX_OBSTACLES, MAX_PLANNING_JOINTS,
};
pub use crate::sim::{
    DEFAULT_MAX_STEPS, DEFAULT_MAX_TRACE_MB, PLOT_BYTES_PER_POINT, TRACE_BYTES_PER_ITEM,
};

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
    use super::*;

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
