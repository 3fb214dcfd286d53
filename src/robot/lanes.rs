//! The lane type of the batched kernel (`robot::batch`, `collision::batch`): four f64 lanes
//! with `wide::f64x4`'s names and semantics, written as per-lane operations that the compiler
//! vectorises, and the runtime choice of the instructions they compile to ([`Simd`]; the
//! entry points of `collision::batch` hold the two compilations).
//!
//! # Why not `wide::f64x4`
//!
//! `wide` picks its instructions at compile time from the target features, so a default
//! x86-64 build (SSE2, `-C target-cpu` unset) runs every `f64x4` operation as two 128-bit
//! ones even on an AVX2 machine, and a function compiled with `#[target_feature(enable =
//! "avx2")]` around it does not change that (its SSE2 intrinsics stay 128-bit: 56 of 4 065
//! vector instructions of such a wrapper used `ymm` registers). Measured in one
//! `benches/check.rs` run (2026-12-17): batched verdict of 4 configurations 611 ns in the
//! default build against 351 ns in a `-C target-cpu=native` build. Plain per-lane
//! operations, always inlined, compile to 128-bit instructions in the default build and to
//! 256-bit ones inside a function with AVX2 enabled, so one binary gets both and picks at run
//! time (`Simd::detect`): the kernel's entry points have a copy compiled with
//! `#[target_feature(enable = "avx2")]`, and every function between them and the lane
//! operations is `#[inline(always)]`, so the whole chain is compiled twice. (The AVX2 copy
//! keeps the kinematics, the singularity measures and the posing as AVX2 functions of their
//! own, `BatchChain::forward_kinematics_avx2` and the like: one function for all of it ran
//! short of vector registers, about 5 % slower.)
//!
//! # Semantics
//!
//! Every operation is the IEEE-754 operation per lane, rounded once (the compiler never
//! fuses a multiply and an add without fast-math flags, which Rust never sets), so results
//! are bit for bit the same in every instruction set, and equal to scalar f64 arithmetic.
//! `max`/`min` are `f64::max`/`f64::min` (a NaN operand yields the other one, as `wide`'s;
//! of `+0` and `−0` either may come back, which the kernel's clamps do not see).
//! Comparisons yield masks in the lanes (all bits one for true, zero for false), for
//! `bitselect` and `to_bitmask` (by SSE2's `movmskpd`, or AVX's in the AVX2 copy), as in
//! `wide`.

#![allow(non_camel_case_types)]

use std::ops::{
    Add, AddAssign, BitAnd, BitOr, BitXor, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign,
};

/// Four f64 lanes (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(32))]
pub struct f64x4([f64; 4]);

/// Applies `f` to every lane.
#[inline(always)]
fn map(a: f64x4, f: impl Fn(f64) -> f64) -> f64x4 {
    f64x4([f(a.0[0]), f(a.0[1]), f(a.0[2]), f(a.0[3])])
}

/// Applies `f` to every pair of lanes.
#[inline(always)]
fn zip(a: f64x4, b: f64x4, f: impl Fn(f64, f64) -> f64) -> f64x4 {
    f64x4([
        f(a.0[0], b.0[0]),
        f(a.0[1], b.0[1]),
        f(a.0[2], b.0[2]),
        f(a.0[3], b.0[3]),
    ])
}

/// A comparison's mask lane.
#[inline(always)]
fn mask(t: bool) -> f64 {
    f64::from_bits(if t { u64::MAX } else { 0 })
}

/// Applies `f` to the bits of every pair of lanes.
#[inline(always)]
fn zip_bits(a: f64x4, b: f64x4, f: impl Fn(u64, u64) -> u64) -> f64x4 {
    zip(a, b, |x, y| f64::from_bits(f(x.to_bits(), y.to_bits())))
}

impl f64x4 {
    /// Every lane 0.
    pub const ZERO: f64x4 = f64x4([0.0; 4]);
    /// Every lane 1.
    pub const ONE: f64x4 = f64x4([1.0; 4]);

    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f64) -> f64x4 {
        f64x4([x; 4])
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; 4] {
        self.0
    }

    /// The lanes as an array reference.
    #[inline(always)]
    pub fn as_array(&self) -> &[f64; 4] {
        &self.0
    }

    /// Square root per lane.
    #[inline(always)]
    pub fn sqrt(self) -> f64x4 {
        map(self, f64::sqrt)
    }

    /// `f64::abs` per lane (clears the sign bit).
    #[inline(always)]
    pub fn abs(self) -> f64x4 {
        map(self, f64::abs)
    }

    /// `f64::max` per lane.
    #[inline(always)]
    pub fn max(self, rhs: f64x4) -> f64x4 {
        zip(self, rhs, f64::max)
    }

    /// `f64::min` per lane.
    #[inline(always)]
    pub fn min(self, rhs: f64x4) -> f64x4 {
        zip(self, rhs, f64::min)
    }

    /// Mask of `self == rhs` per lane (false if either is NaN).
    #[inline(always)]
    pub fn simd_eq(self, rhs: f64x4) -> f64x4 {
        zip(self, rhs, |a, b| mask(a == b))
    }

    /// Mask of `self < rhs` per lane.
    #[inline(always)]
    pub fn simd_lt(self, rhs: f64x4) -> f64x4 {
        zip(self, rhs, |a, b| mask(a < b))
    }

    /// Mask of `self <= rhs` per lane.
    #[inline(always)]
    pub fn simd_le(self, rhs: f64x4) -> f64x4 {
        zip(self, rhs, |a, b| mask(a <= b))
    }

    /// Mask of `self > rhs` per lane.
    #[inline(always)]
    pub fn simd_gt(self, rhs: f64x4) -> f64x4 {
        zip(self, rhs, |a, b| mask(a > b))
    }

    /// Mask of `self >= rhs` per lane.
    #[inline(always)]
    pub fn simd_ge(self, rhs: f64x4) -> f64x4 {
        zip(self, rhs, |a, b| mask(a >= b))
    }

    /// The lanes' sign bits, lane `i` in bit `i` (of a mask: which lanes are true).
    #[inline(always)]
    pub fn to_bitmask(self) -> u32 {
        // Per lane the compiler vectorises this poorly (shifts, shuffles and ORs, and it
        // splits the comparison before it into halves); SSE2, the x86-64 baseline, has the
        // instruction, and two of them cost little in the AVX2 copy too.
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{__m128d, _mm_movemask_pd};
            // SAFETY: `[f64; 4]` and `[__m128d; 2]` have the same size, and any bits are a
            // valid `__m128d`.
            let [lo, hi]: [__m128d; 2] = unsafe { std::mem::transmute(self.0) };
            // SAFETY: SSE2 is part of every x86-64 CPU.
            let (lo, hi) = unsafe { (_mm_movemask_pd(lo), _mm_movemask_pd(hi)) };
            (lo | (hi << 2)) as u32
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let s = |i: usize| u32::from(self.0[i].is_sign_negative()) << i;
            s(0) | s(1) | s(2) | s(3)
        }
    }

    /// [`f64x4::to_bitmask`] by AVX's one instruction (`vmovmskpd` on 256 bits).
    ///
    /// # Safety
    /// The CPU must have AVX. Call it only from code that runs inside a
    /// `#[target_feature(enable = "avx2")]` function, so it is inlined there (elsewhere it
    /// is a call into an AVX function, correct on such a CPU but slow).
    #[inline(always)]
    pub unsafe fn to_bitmask_avx2(self) -> u32 {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{__m256d, _mm256_movemask_pd};
            // SAFETY: same size, any bits are a valid `__m256d`; AVX by the contract.
            let v: __m256d = unsafe { std::mem::transmute(self.0) };
            // SAFETY: the CPU has AVX, by the contract.
            unsafe { _mm256_movemask_pd(v) as u32 }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.to_bitmask()
        }
    }

    /// Per bit: `if_one` where `self` (a mask) has a one, else `if_zero`.
    #[inline(always)]
    pub fn bitselect(self, if_one: f64x4, if_zero: f64x4) -> f64x4 {
        let pick = |m: f64, a: f64, b: f64| {
            let m = m.to_bits();
            f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
        };
        let (a, b) = (if_one.0, if_zero.0);
        f64x4(each4(|i| pick(self.0[i], a[i], b[i])))
    }
}

/// `[f(0), f(1), f(2)]`. The kernel builds its small arrays with this rather than
/// `std::array::from_fn`, whose machinery is not always inlined: a call that is not inlined
/// runs in the default build's instructions and hands its lanes back through memory (in the
/// AVX2 copy, 128-bit stores read back by 256-bit loads, which stall).
#[inline(always)]
pub fn each3<T>(mut f: impl FnMut(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// `[f(0), f(1), f(2), f(3)]` (see [`each3`]).
#[inline(always)]
pub fn each4<T>(mut f: impl FnMut(usize) -> T) -> [T; 4] {
    [f(0), f(1), f(2), f(3)]
}

impl From<[f64; 4]> for f64x4 {
    #[inline(always)]
    fn from(lanes: [f64; 4]) -> f64x4 {
        f64x4(lanes)
    }
}

/// An arithmetic operator between lanes, with a scalar on either side (splatted, as in
/// `wide`) and its assigning form.
macro_rules! lane_op {
    ($trait:ident, $method:ident, $assign:ident, $assign_method:ident, $op:tt) => {
        impl $trait for f64x4 {
            type Output = f64x4;
            #[inline(always)]
            fn $method(self, rhs: f64x4) -> f64x4 {
                zip(self, rhs, |a, b| a $op b)
            }
        }
        impl $trait<f64> for f64x4 {
            type Output = f64x4;
            #[inline(always)]
            fn $method(self, rhs: f64) -> f64x4 {
                map(self, |a| a $op rhs)
            }
        }
        impl $trait<f64x4> for f64 {
            type Output = f64x4;
            #[inline(always)]
            fn $method(self, rhs: f64x4) -> f64x4 {
                map(rhs, |b| self $op b)
            }
        }
        impl $assign for f64x4 {
            #[inline(always)]
            fn $assign_method(&mut self, rhs: f64x4) {
                *self = *self $op rhs;
            }
        }
    };
}

lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);
lane_op!(Div, div, DivAssign, div_assign, /);

macro_rules! bit_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for f64x4 {
            type Output = f64x4;
            #[inline(always)]
            fn $method(self, rhs: f64x4) -> f64x4 {
                zip_bits(self, rhs, |a, b| a $op b)
            }
        }
    };
}

bit_op!(BitAnd, bitand, &);
bit_op!(BitOr, bitor, |);
bit_op!(BitXor, bitxor, ^);

impl Neg for f64x4 {
    type Output = f64x4;
    #[inline(always)]
    fn neg(self) -> f64x4 {
        map(self, |a| -a)
    }
}

/// Which instructions the batched kernel runs: chosen once per checker, at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Simd {
    /// What the build targets (SSE2 on a default x86-64 build; NEON on aarch64).
    Portable,
    /// AVX2 (x86-64 only, when the CPU has it): 256-bit operations on all four lanes.
    Avx2,
}

impl Simd {
    /// The best this CPU runs: [`Simd::Avx2`] where available, else [`Simd::Portable`].
    pub fn detect() -> Simd {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            return Simd::Avx2;
        }
        Simd::Portable
    }

    /// Every choice this CPU can run, [`Simd::Portable`] first (for tests and benchmarks that
    /// compare them).
    pub fn available() -> Vec<Simd> {
        let mut all = vec![Simd::Portable];
        if Simd::detect() == Simd::Avx2 {
            all.push(Simd::Avx2);
        }
        all
    }

    /// Short name for reports and benchmark ids: `portable` or `avx2`.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Portable => "portable",
            Simd::Avx2 => "avx2",
        }
    }
}

#[cfg(test)]
mod tests {
    use std::hint::black_box;

    use super::*;

    /// Awkward operands: signed zeros, subnormals, infinities, NaNs (two payloads), extremes.
    const SPECIAL: [f64; 14] = [
        0.0,
        -0.0,
        1.0,
        -1.5,
        f64::MIN_POSITIVE,
        -5e-324,
        f64::MAX,
        f64::MIN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        -f64::NAN,
        1e-300,
        3.0e300,
    ];

    /// Every operation of `f64x4` on every pair of [`SPECIAL`] values (and on lanes mixing
    /// them), bit for bit against the scalar f64 operation: the failures. Always inlined, so
    /// the operations compile in the caller's instruction set; the operands pass through
    /// `black_box`, so the compiler cannot fold them.
    #[inline(always)]
    fn op_failures() -> Vec<String> {
        let mut failures = Vec::new();
        {
            for (i, &a) in SPECIAL.iter().enumerate() {
                for (j, &b) in SPECIAL.iter().enumerate() {
                    // Lane k holds the pair (a, b) rotated through the table, so the four
                    // lanes differ.
                    let pick = |k: usize, base: usize| SPECIAL[(base + 3 * k) % SPECIAL.len()];
                    let xa = black_box(f64x4::from([a, pick(1, i), pick(2, i), pick(3, i)]));
                    let xb = black_box(f64x4::from([b, pick(1, j), pick(2, j), pick(3, j)]));
                    let (la, lb) = (xa.to_array(), xb.to_array());
                    let same = |name: &str, got: f64x4, want: &dyn Fn(f64, f64) -> f64| {
                        for k in 0..4 {
                            let w = want(la[k], lb[k]);
                            let g = got.to_array()[k];
                            // NaN results must be NaN; other results equal in every bit,
                            // except that `max`/`min` of two zeros may be either zero
                            // (`f64::max` leaves it unspecified; the kernel only clamps).
                            let zeros = matches!(name, "max" | "min") && w == 0.0 && g == 0.0;
                            let ok = if w.is_nan() {
                                g.is_nan()
                            } else {
                                zeros || g.to_bits() == w.to_bits()
                            };
                            if !ok {
                                return Some(format!(
                                    "{name}({}, {}) = {g}, want {w}",
                                    la[k], lb[k]
                                ));
                            }
                        }
                        None
                    };
                    let m = |t: bool| f64::from_bits(if t { u64::MAX } else { 0 });
                    let cases = [
                        same("add", xa + xb, &|x, y| x + y),
                        same("sub", xa - xb, &|x, y| x - y),
                        same("mul", xa * xb, &|x, y| x * y),
                        same("div", xa / xb, &|x, y| x / y),
                        same("mul scalar", xa * b, &|x, _| x * b),
                        same("scalar sub", a - xb, &|_, y| a - y),
                        same("neg", -xa, &|x, _| -x),
                        same("sqrt", xa.sqrt(), &|x, _| x.sqrt()),
                        same("abs", xa.abs(), &|x, _| x.abs()),
                        same("max", xa.max(xb), &|x, y| x.max(y)),
                        same("min", xa.min(xb), &|x, y| x.min(y)),
                        same("eq", xa.simd_eq(xb), &|x, y| m(x == y)),
                        same("lt", xa.simd_lt(xb), &|x, y| m(x < y)),
                        same("le", xa.simd_le(xb), &|x, y| m(x <= y)),
                        same("gt", xa.simd_gt(xb), &|x, y| m(x > y)),
                        same("ge", xa.simd_ge(xb), &|x, y| m(x >= y)),
                        same("xor", xa ^ xb, &|x, y| {
                            f64::from_bits(x.to_bits() ^ y.to_bits())
                        }),
                        same("and", xa & xb, &|x, y| {
                            f64::from_bits(x.to_bits() & y.to_bits())
                        }),
                        same("or", xa | xb, &|x, y| {
                            f64::from_bits(x.to_bits() | y.to_bits())
                        }),
                    ];
                    failures.extend(cases.into_iter().flatten());
                    // Masks select per bit and report their sign bits.
                    let mask = xa.simd_lt(xb);
                    let picked = mask.bitselect(xa, xb).to_array();
                    let bits: u32 = (0..4).map(|k| u32::from(la[k] < lb[k]) << k).sum();
                    if mask.to_bitmask() != bits {
                        failures.push(format!("to_bitmask {la:?} < {lb:?}"));
                    }
                    if xa.to_bitmask()
                        != (0..4)
                            .map(|k| u32::from(la[k].is_sign_negative()) << k)
                            .sum::<u32>()
                    {
                        failures.push(format!("sign bits of {la:?}"));
                    }
                    for k in 0..4 {
                        let w = if la[k] < lb[k] { la[k] } else { lb[k] };
                        if picked[k].to_bits() != w.to_bits() {
                            failures.push(format!("bitselect lane {k} of {la:?} / {lb:?}"));
                        }
                    }
                }
            }
        }
        failures
    }

    fn assert_none(failures: Vec<String>) {
        assert!(
            failures.is_empty(),
            "{} failures, first: {:?}",
            failures.len(),
            &failures[..failures.len().min(5)]
        );
    }

    #[test]
    fn lane_operations_equal_scalar_f64_in_the_default_compilation() {
        assert_none(op_failures());
    }

    /// The same operations compiled inside an AVX2 function (where the CPU has it), as the
    /// kernel's AVX2 copy compiles them.
    #[test]
    fn lane_operations_equal_scalar_f64_in_the_avx2_compilation() {
        #[cfg(target_arch = "x86_64")]
        {
            if Simd::detect() != Simd::Avx2 {
                println!("no AVX2 on this CPU: nothing to compare");
                return;
            }
            #[target_feature(enable = "avx2")]
            fn avx2() -> Vec<String> {
                op_failures()
            }
            // SAFETY: the CPU has AVX2 (checked above).
            assert_none(unsafe { avx2() });
        }
    }

    #[test]
    fn detect_is_available_and_names_are_distinct() {
        assert!(Simd::available().contains(&Simd::detect()));
        assert_eq!(Simd::available()[0], Simd::Portable);
        assert_ne!(Simd::Portable.name(), Simd::Avx2.name());
    }
}
