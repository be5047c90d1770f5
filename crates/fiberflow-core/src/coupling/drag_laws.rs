//! Drag coefficients of slender fibers in Stokes flow.
//!
//! Resistive-force theory for a slender body of length `L` and radius `a` (Cox 1970, *J. Fluid
//! Mech.* 44, eqs. 7.1–7.2 to leading order in `1/ln(2L/a)`): a unit length moving with velocity
//! `w` relative to the fluid feels `ξ∥ (w·t) t + ξ⊥ (w − (w·t) t)` with
//! `ξ⊥ = 4πμ / (ln(2L/a) + ½)` and `ξ∥ = 2πμ / (ln(2L/a) − ½)`, μ the dynamic viscosity (Pa·s).
//! `L` is the whole fiber's length (the logarithm is a property of the body, not of the
//! discretization); each particle gets the coefficient times its share of the length.
//! For stubby bodies (`ln(2L/a) < 1.5`) the logarithm is clamped at 1.5 so the coefficients stay
//! positive and bounded; a lone bead uses Stokes' sphere drag `6πμa`.

use std::f32::consts::PI;

/// `(ξ∥, ξ⊥)` (N·s/m², drag per unit length per unit velocity) for dynamic viscosity `mu` (Pa·s),
/// radius `a` (m) and body length `len` (m).
#[inline]
pub fn cox1970(mu: f32, a: f32, len: f32) -> (f32, f32) {
    let l = (2.0 * len / a).ln().max(1.5);
    (2.0 * PI * mu / (l - 0.5), 4.0 * PI * mu / (l + 0.5))
}

/// Stokes drag coefficient `6πμa` (kg/s) of a sphere of radius `a`.
#[inline]
pub fn stokes_sphere(mu: f32, a: f32) -> f32 {
    6.0 * PI * mu * a
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn normal_drag_is_about_twice_tangential_for_long_fibers() {
        let (par, perp) = cox1970(1e-3, 1e-4, 0.1);
        // ln(2000) = 7.6: ratio 2(ln−½)/(ln+½) = 1.75.
        let lnr = (2000.0f32).ln();
        assert!((perp / par - 2.0 * (lnr - 0.5) / (lnr + 0.5)).abs() < 1e-5);
        assert!((perp - 4.0 * PI * 1e-3 / (lnr + 0.5)).abs() < 1e-9);
    }
}
