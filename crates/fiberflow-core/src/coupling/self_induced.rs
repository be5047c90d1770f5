//! The undisturbed fluid velocity at a fiber particle: the self-induced velocity added back.
//!
//! In point-force two-way coupling a particle's own force, spread onto the faces around it, slows
//! the fluid it then interpolates: the drag it feels, computed from that disturbed velocity, falls
//! short of the law's, and more so the finer the grid (the same force in a smaller fluid volume).
//! A drag law is stated for the *undisturbed* velocity, so the coupler estimates the particle's
//! self-induced velocity and adds it back before evaluating the law, after the undisturbed-
//! velocity corrections of Horwitz & Mani (2016, *J. Comput. Phys.* 318, 85–109: the disturbance
//! of a point force in the discrete solver, proportional to the force over the fluid it is spread
//! into) and Balachandar, Liu & Lakhote (2019, *J. Comput. Phys.* 376, 160–185: its steady value
//! from the balance of advection and diffusion of the force across the kernel width).
//!
//! # The estimate
//! The force `f_q` of each particle `q` is spread with weights `w_qf`; the fluid of face `f`
//! (mass `ρdx³`) accumulates it over the time `τ` that fluid stays in the kernel, and particle `p`
//! reads the disturbance back with its own weights:
//! `Δu_p = τ/(ρdx³) · Σ_f w_pf Σ_q w_qf f_q ≈ K_p f_p`, `K_p = τ S_p/(ρdx³)`,
//! with `S_p = Σ_f w_pf W_f` along the force (`W_f = Σ_q w_qf`, the load of
//! [`super::shared_relaxation`]: the neighbours on the same faces, which the grid cannot tell
//! apart from the particle, pushing the same way) and the residence time from advection at the
//! speed `ū` at which the kernel's fluid crosses it and viscous diffusion across the kernel,
//! `τ = dx²/(βν) · ln(1 + β ℓ/dx)`, `ℓ = min(ν/(α ū), L)`: the advective time `dx/(α ū)` when
//! the Oseen length `ν/(α ū)` is below dx, growing logarithmically beyond it (the 2-D Oseen/Stokes
//! far field of a line force), at most to the fiber's length `L`. `ū` is the mean of the
//! interpolated and the undisturbed relative speeds (the fluid enters the kernel undisturbed and
//! is slowed inside it). `α` = [`ALPHA`], `β` = [`BETA`] are fitted once to this solver (a fixed
//! fiber across a uniform stream at Re_d = 1–1000, `tests/coupling_uniform_stream.rs`).
//!
//! With `w` the interpolated (disturbed) relative velocity, the undisturbed one solves
//! `w∞ = w + K c(w∞) w∞` per principal direction, i.e. the law's coefficient `c(w∞)` acts on `w`
//! amplified to `c/(1 − K c)`; a few fixed-point sweeps solve it (`K c ≲ 0.3` in practice).
//!
//! # Limits
//! - Steady: the estimate is the disturbance once the kernel's fluid has been replaced a few
//!   times (after ~`τ`); within `τ` of an impulsive start it over-corrects.
//! - Local: only the faces the kernel touches count; the long-range part of the disturbance
//!   (the wake of a fiber, its Stokes/Oseen far field) is resolved by the grid and kept.
//! - Fitted for grid Reynolds numbers `|w| dx/ν ≳ 5`. In creeping flow on the grid scale the
//!   resolved disturbance grows more steeply with 1/dx than the logarithm above: a rod settling
//!   two-way at Re_d = 0.1 (`|w| dx/ν` = 1 and ½) falls at 0.85 and 1.05 of the law's speed at
//!   dx and dx/2 (1.27 and 1.44 uncorrected).
//! - `K c` is capped at [`MAX_KC`]: a force that would stop the fluid of its cells within `τ`
//!   (a fiber much thicker than the grid can carry) is not corrected further.
//! - Only the cylinder law uses it (the law whose force is stated for an undisturbed stream);
//!   one-way coupling has no self-induced velocity.

/// Advective part of the kernel's inverse residence time, `α |w|/dx` (fitted).
pub const ALPHA: f32 = 1.2;
/// Diffusive part of the kernel's inverse residence time, `β ν/dx²` (fitted).
pub const BETA: f32 = 1.0;
/// The largest `K c` corrected (amplification at most `1/(1 − MAX_KC)`).
pub const MAX_KC: f32 = 0.5;
/// Fixed-point sweeps for `w∞`.
const SWEEPS: usize = 2;

/// Self-mobility `K` (m/s per N) of a particle with load overlap `share` (`S_p`, dimensionless)
/// at undisturbed relative speed `speed` (m/s), fluid density `rho`, viscosity `nu`, spacing `dx`,
/// on a fiber `len` long (the longest reach of its disturbance in creeping flow).
#[inline]
pub fn self_mobility(share: f32, speed: f32, rho: f32, nu: f32, dx: f32, len: f32) -> f32 {
    let (al, be) = (ALPHA, BETA);
    // τ = dx²/(βν) ln(1 + βℓ/dx), ℓ = min(ν/(αū), L): → dx/(αū) when ℓ ≪ dx.
    let reach = if al * speed * len > nu { nu / (al * speed) } else { len };
    let tau = if nu > 0.0 {
        dx * dx / (be * nu) * (be * reach / dx).ln_1p()
    } else if speed > 0.0 {
        dx / (al * speed)
    } else {
        0.0
    };
    share * tau / (rho * dx * dx * dx)
}

/// The amplification `1/(1 − K c)` of a coefficient `c` (kg/s) at self-mobility `k`.
#[inline]
fn amplification(kc: f32) -> f32 {
    1.0 / (1.0 - kc.clamp(0.0, MAX_KC))
}

/// Drag coefficients `(c∥, c⊥)` (kg/s) acting on the interpolated relative velocity, whose
/// tangential and normal magnitudes are `wt`, `wn` (m/s), such that the force is the law's at
/// the undisturbed velocity. `law(wt, wn)` gives the law's secant coefficients at relative
/// speeds `wt`, `wn`; `mobility(speed)` the self-mobility (m/s per N) when the kernel's fluid
/// crosses it at `speed`, here the mean of the interpolated and the undisturbed speeds.
#[inline]
pub fn undisturbed_coefficients(
    wt: f32,
    wn: f32,
    mobility: impl Fn(f32) -> f32,
    law: impl Fn(f32, f32) -> (f32, f32),
) -> (f32, f32) {
    let w = (wt * wt + wn * wn).sqrt();
    let mut c = law(wt, wn);
    let mut amp = (1.0, 1.0);
    let mut k = mobility(w);
    for _ in 0..SWEEPS {
        amp = (amplification(k * c.0), amplification(k * c.1));
        let (ut, un) = (wt * amp.0, wn * amp.1);
        c = law(ut, un);
        k = mobility(0.5 * (w + (ut * ut + un * un).sqrt()));
    }
    (c.0 * amp.0, c.1 * amp.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For a linear law the fixed point is exact: the corrected force `c/(1 − Kc)·w` equals the
    /// law's force `c·w∞` at `w∞ = w + K·c·w∞`.
    #[test]
    fn corrected_force_is_the_laws_force_at_the_undisturbed_velocity() {
        let (c, k, w) = (2.0f32, 0.1f32, 0.3f32);
        let (_, cn) = undisturbed_coefficients(0.0, w, |_| k, |_, _| (c, c));
        let w_inf = w / (1.0 - k * c);
        assert!((cn * w - c * w_inf).abs() < 1e-6);
        // A quadratic law, c = q|w∞|: f = q w∞², w∞ = w + K q w∞² (the smaller root).
        let q = 1.5f32;
        let (_, cn) = undisturbed_coefficients(0.0, w, |_| k, |_, un| (0.0, q * un));
        let w_inf = (1.0 - (1.0 - 4.0 * k * q * w).sqrt()) / (2.0 * k * q);
        assert!(
            ((cn * w) / (q * w_inf * w_inf) - 1.0).abs() < 2e-3,
            "{} vs {}",
            cn * w,
            q * w_inf * w_inf
        );
    }

    /// The correction is capped: with `K c` beyond the cap the amplification is `1/(1 − MAX_KC)`.
    #[test]
    fn amplification_is_capped() {
        let (_, cn) = undisturbed_coefficients(0.0, 1.0, |_| 10.0, |_, _| (1.0, 1.0));
        assert!((cn - 1.0 / (1.0 - MAX_KC)).abs() < 1e-6);
    }
}
