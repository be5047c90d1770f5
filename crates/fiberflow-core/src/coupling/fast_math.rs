//! The cube root and `ln(1 + x)` of the cylinder law and its self-mobility, evaluated per
//! particle several times a step: within a few ulp of the correctly rounded values, in fewer
//! cycles than the platform's `cbrtf` and `log1pf`.
//!
//! - [`cbrt`]: the exponent divided by three on the bit pattern (the initial estimate of fdlibm's
//!   `cbrtf`, within 5%), refined by two steps of Halley's iteration
//!   `y ← y (y³ + 2x)/(2y³ + x)`, whose error cubes each step (5·10⁻² → 10⁻⁴ → 10⁻¹², then the
//!   f32 rounding of the last step): within 3 ulp.
//! - [`ln_1p_over`]: `k ln(1 + y)/y` (the regularized Oseenlet's logarithm over its argument) by
//!   Kahan's formula `ln(u)·k/(u − 1)`, `u = 1 ⊕ y` (Goldberg 1991, *ACM Comput. Surv.* 23,
//!   Theorem 4): the rounding of `1 + y` cancels between the logarithm and its divisor, so one
//!   `ln` and one division replace `log1pf` and the division by `y`; within 3 ulp.

/// `x^(1/3)` (within 3 ulp for normal positive `x`; the platform's `cbrt` elsewhere).
#[inline]
pub fn cbrt(x: f32) -> f32 {
    if !(f32::MIN_POSITIVE..f32::INFINITY).contains(&x) {
        return x.cbrt();
    }
    // fdlibm's B1 = (127 − 127/3 − 0.03306235651)·2²³: the biased exponent over three.
    let y = f32::from_bits(x.to_bits() / 3 + 709_958_130);
    let y3 = y * y * y;
    let y = y * ((y3 + 2.0 * x) / (2.0 * y3 + x));
    let y3 = y * y * y;
    y * ((y3 + 2.0 * x) / (2.0 * y3 + x))
}

/// `ln(1 + k x)/x` for `k x ≥ 0` (`k` where `1 + k x` rounds to 1).
#[inline]
pub fn ln_1p_over(k: f32, x: f32) -> f32 {
    let u = 1.0 + k * x;
    if u > 1.0 {
        u.ln() * k / (u - 1.0)
    } else {
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f32, b: f32) -> u32 {
        a.to_bits().abs_diff(b.to_bits())
    }

    /// The cube root is within 3 ulp of the correctly rounded one over 60 decades.
    #[test]
    fn cube_root_is_within_three_ulp() {
        let mut x = 1e-30f32;
        let mut worst = 0;
        while x < 1e30 {
            worst = worst.max(ulps(cbrt(x), (x as f64).cbrt() as f32));
            x *= 1.000_37;
        }
        assert!(worst <= 3, "{worst} ulp");
        assert_eq!(cbrt(0.0), 0.0);
        assert_eq!(cbrt(8.0), 2.0);
    }

    /// `ln(1 + kx)/x` is within 3 ulp of the correctly rounded value from `kx` = 10⁻¹² (where
    /// `1 + kx` rounds to 1) to 10⁸.
    #[test]
    fn log_over_argument_is_within_three_ulp() {
        let mut worst = 0;
        for k in [0.37f32, 1.0, 3.494] {
            let mut x = 1e-12f32;
            while x < 1e8 {
                let want = ((k as f64) * (x as f64)).ln_1p() / x as f64;
                worst = worst.max(ulps(ln_1p_over(k, x), want as f32));
                x *= 1.000_71;
            }
        }
        assert!(worst <= 3, "{worst} ulp");
        assert_eq!(ln_1p_over(2.0, 0.0), 2.0);
    }
}
