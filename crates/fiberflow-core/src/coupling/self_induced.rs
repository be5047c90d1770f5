//! The undisturbed fluid velocity at a fiber particle: the self-induced velocity added back.
//!
//! In point-force two-way coupling a particle's own force, spread onto the faces around it, slows
//! the fluid it then interpolates: the drag it feels, computed from that disturbed velocity, falls
//! short of the law's, and more so the finer the grid (the same force in a smaller fluid volume).
//! A drag law is stated for the *undisturbed* velocity, so the coupler estimates the particle's
//! self-induced velocity and adds it back before evaluating the law (the undisturbed-velocity
//! correction of Horwitz & Mani 2016, *J. Comput. Phys.* 318, 85–109, in the steady form of
//! Balachandar, Liu & Lakhote 2019, *J. Comput. Phys.* 376, 160–185: the disturbance of a
//! regularized Oseenlet at its own centre, as a function of the kernel's Reynolds number).
//!
//! # The estimate
//! A fiber is a line force. A line force `f` (N/m) spread with a Gaussian of width `σ` into a
//! stream of speed `U`, read back with the same Gaussian, has the steady (Oseen) self-velocity
//! `Δu = f Φ(Re_σ)/(4πμ)`, `Re_σ = Uσ/ν`, with
//! `Φ = (4/π) ∫₀^{π/2} sin²θ I(Re_σ cos θ) dθ`, `I(a) = ∫₀^∞ q e^{−q²/2}/(q² + a²) dq`
//! (the Fourier integral of the 2-D Oseen tensor against the kernel twice). Its limits are
//! - creeping: `Φ → ln(κ₀/Re_σ)`, `κ₀ = 2√2 e^{(1−γ)/2} = 3.494`: Lamb's (1911) Oseen drag of a
//!   cylinder, `4πμU/(ln(3.703 ν/(U a)))`, with the kernel in place of the cylinder (`σ = 1.06 a`);
//! - advective: `Φ → √(2π)/Re_σ`, i.e. `Δu = f/(√(8π) ρ U σ)`: the momentum the force gives the
//!   fluid crossing the kernel.
//!
//! Here `Φ ≈ ln(1 + κ₀/Re_σ)·(3/Re_σ + √(2π)/κ₀)/(3/Re_σ + 1)`, within 1.5% of the integral for
//! all `Re_σ` (`tests` below). Per particle, `f = F_p n_p/dx` with `n_p = S_p/s_p` the number of
//! particles the grid cannot tell apart from `p` (`S_p = Σ_f w_pf W_f` along the force, `W_f` the
//! load of [`super::shared_relaxation`], over the particle's own `s_p = Σ_f w_pf²`: `dx/h` on a
//! fiber of particles `h ≤ dx` apart, more where fibers share cells, 1 for a lone particle), times
//! `(s_p/s̄)^½` (`s̄` the kernel's mean `s_p`): the disturbance near the kernel grows with the
//! particle's overlap with its own faces, which the far field does not see. So
//! `Δu_p = K_p F_p`, `K_p = n_p (s_p/s̄)^½ Φ(Re_σ)/(4πμ dx)`, with `σ` = [`SIGMA_OVER_DX`]·dx fitted
//! once to this solver (a fixed fiber across a uniform stream at Re_d = 1–1000,
//! `tests/coupling_uniform_stream.rs`), `U` the undisturbed relative speed, and the Oseen length
//! `ν/U` cut at the fiber's length `L` (beyond it a finite fiber's field decays as a point force's).
//! In creeping flow on the grid scale (`Re_σ ≲ 1`) the solver's kernel disturbs its centre less
//! than that Gaussian: it acts in the logarithm like one [`CREEPING_WIDTH`] times wider
//! ([`kernel_phi_over_x`]; fitted once to a rod settling two-way at Re_d = 0.1,
//! `tests/coupling_terminal_velocity.rs`), which keeps the advective limit above.
//!
//! With `w` the interpolated (disturbed) relative velocity, the undisturbed one solves
//! `w∞ = w + K c(w∞) w∞` per principal direction, i.e. the law's coefficient `c(w∞)` acts on `w`
//! amplified to `c/(1 − K c)`. Two fixed-point sweeps solve it with the law and `K` evaluated
//! twice per particle: at `w`, which gives the amplification `a₁ = 1/(1 − K(w) c(w))`, and at
//! `u₁ = a₁ w`, which gives `a₂`; the law at `u₂ = a₂ w` is taken on the secant through its two
//! values instead of a third evaluation. Against the converged fixed point the coefficients err
//! by at most 2% where a fiber's particles are ≥ dx/2 apart (line factor ≤ 2) at Re_d ≥ 0.3 and 3%
//! in creeping flow (`tests` below).
//!
//! # Limits
//! - Steady: the estimate is the disturbance once the kernel's fluid has been replaced a few
//!   times (after ~`σ/U` or `σ²/ν`); within that time of an impulsive start it over-corrects.
//! - Measured (`tests/`): a fixed fiber in a stream at Re_d = 1–1000 (`U dx/ν` = 10–10⁴) feels
//!   within 2% of the law's drag at dx and dx/2; a rod settling at Re_d = 0.1 (`U dx/ν` = 1 and ½,
//!   the coarse cell one Oseen length) falls at 0.96 and 1.00 of the law's speed (1.28 and 1.40
//!   uncorrected) in a box 24 Oseen lengths wide; narrower boxes slow it (12 wide: −4%).
//! - `K c` is capped at [`MAX_KC`]: a force that would stop the fluid of its cells (a fiber much
//!   thicker than the grid can carry) is not corrected further.
//! - Only the cylinder law uses it (the law whose force is stated for an undisturbed stream);
//!   one-way coupling has no self-induced velocity.

use super::fast_math;

/// `2√2 e^{(1−γ)/2}`: the creeping-flow limit `Φ → ln(κ₀/Re_σ)` of the regularized Oseenlet.
const KAPPA0: f32 = 3.494_23;
/// `√(2π)/κ₀`: the advective limit `Φ → √(2π)/Re_σ` relative to `κ₀/Re_σ`.
const INERTIAL: f32 = 0.717_362;
/// The kernel's effective Gaussian width over the grid spacing, `σ/dx` (fitted once to this
/// solver: a fixed fiber across a uniform stream, `tests/coupling_uniform_stream.rs`).
pub const SIGMA_OVER_DX: f32 = 0.7;
/// In creeping flow the solver's kernel disturbs the fluid at its centre like a Gaussian this
/// many times wider than [`SIGMA_OVER_DX`] (`σ_c ≈ 2.1 dx` in the logarithm; fitted once: a rod
/// settling two-way at Re_d = 0.1, `tests/coupling_terminal_velocity.rs`).
pub const CREEPING_WIDTH: f32 = 3.0;
/// The largest `K c` corrected (amplification at most `1/(1 − MAX_KC)`).
pub const MAX_KC: f32 = 0.8;

/// `Φ(x)/x`, `x = 1/Re_σ`: the regularized Oseenlet's self-velocity `Δu = f Φ/(4πμ)` of a
/// Gaussian of width `σ` in closed form, `Φ ≈ ln(1 + κ₀ x)·(3x + √(2π)/κ₀)/(3x + 1)`, divided by
/// `x` so that the advective limit `x → 0` (`√(2π)`) needs no `ν`.
#[inline]
pub fn oseen_phi_over_x(x: f32) -> f32 {
    fast_math::ln_1p_over(KAPPA0, x) * (3.0 * x + INERTIAL) / (3.0 * x + 1.0)
}

/// [`oseen_phi_over_x`] of the solver's kernel: the Gaussian's closed form with its width in the
/// logarithm `β(x)` ([`creeping_width`]) times `σ`, `Φ ≈ ln(1 + κ₀ x/β)·(3x + β √(2π)/κ₀)/(3x + 1)`
/// (the same advective limit, `ln(κ₀ x/β)` in creeping flow). With `β = n/d` written as its
/// numerator and denominator, two divisions and one logarithm.
#[inline]
pub fn kernel_phi_over_x(x: f32) -> f32 {
    let xx = x * x;
    let (num, den) = (0.5 + CREEPING_WIDTH * xx, 0.5 + xx);
    let k = KAPPA0 * den / num;
    // ln(1 + k x)/x = k ln(u)/(u − 1), u = 1 ⊕ k x ([`fast_math::ln_1p_over`]), and
    // (3x + √(2π)/κ₀ · β)/(3x + 1) over the common denominator of β, in one division.
    let u = 1.0 + k * x;
    let ratio = 3.0 * x * den + INERTIAL * num;
    if u > 1.0 {
        u.ln() * k * ratio / ((u - 1.0) * (3.0 * x + 1.0) * den)
    } else {
        k * ratio / ((3.0 * x + 1.0) * den)
    }
}

/// The kernel's width in the creeping-flow logarithm over its advective width, at `x = 1/Re_σ`:
/// 1 in the advective limit, [`CREEPING_WIDTH`] in the creeping one,
/// `β = 1 + (CREEPING_WIDTH − 1) x²/(½ + x²)`.
#[inline]
pub fn creeping_width(x: f32) -> f32 {
    let xx = x * x;
    1.0 + (CREEPING_WIDTH - 1.0) * xx / (0.5 + xx)
}

/// The self-mobility of the particles of one fiber, `K = n Φ(Re_σ)/(4πμ dx)` (m/s per N), with
/// what does not depend on the particle computed once.
#[derive(Clone, Copy, Debug)]
pub struct SelfMobility {
    /// `1/(4π ρ dx σ)`.
    pre: f32,
    /// `ν/σ` (m/s): `x = 1/Re_σ` is this over the speed.
    nu_over_sigma: f32,
    /// `ν/L`: below this speed the Oseen length exceeds the fiber and the fiber's length cuts
    /// the logarithm off.
    floor_speed: f32,
}

impl SelfMobility {
    /// For a fiber `len` long (m) on a grid of spacing `dx`, fluid density `rho`, kinematic
    /// viscosity `nu`.
    pub fn new(rho: f32, nu: f32, dx: f32, len: f32) -> Self {
        let sigma = SIGMA_OVER_DX * dx;
        Self {
            pre: 1.0 / (4.0 * std::f32::consts::PI * rho * dx * sigma),
            nu_over_sigma: nu / sigma,
            floor_speed: if len > 0.0 { nu / len } else { 0.0 },
        }
    }

    /// `K` (m/s per N) of a particle with line factor `share` ([`line_factor`]) at undisturbed
    /// relative speed `speed` (m/s).
    #[inline]
    pub fn at(&self, share: f32, speed: f32) -> f32 {
        let u = speed.max(self.floor_speed);
        if u <= 0.0 {
            return 0.0;
        }
        let inv_u = 1.0 / u;
        share * self.pre * inv_u * kernel_phi_over_x(self.nu_over_sigma * inv_u)
    }
}

/// The particle's line factor `n_p (s_p/s̄)^½` from its load overlap `share` (`S_p`) and own
/// overlap `own` (`s_p`) along the force, for `kernel` (`s̄`: `(2/3)³` trilinear, `(3/8)³` Peskin).
#[inline]
pub fn line_factor(share: f32, own: f32, kernel: super::Kernel) -> f32 {
    let mean_own = match kernel {
        super::Kernel::Trilinear => 8.0 / 27.0,
        super::Kernel::Peskin4 => 27.0 / 512.0,
    };
    // n_p (s_p/s̄)^½ = (S_p/s_p)(s_p/s̄)^½ = S_p/(s_p s̄)^½.
    if own > 0.0 {
        share / (own * mean_own).sqrt()
    } else {
        0.0
    }
}

/// The amplifications `1/(1 − K c)` of the two coefficients at `K c` = `kc` (one division).
#[inline]
fn amplifications(kc: (f32, f32)) -> (f32, f32) {
    let (a, b) = (1.0 - kc.0.clamp(0.0, MAX_KC), 1.0 - kc.1.clamp(0.0, MAX_KC));
    let inv = 1.0 / (a * b);
    (b * inv, a * inv)
}

/// Drag coefficients `(c∥, c⊥)` (kg/s) acting on the interpolated relative velocity, whose
/// tangential and normal magnitudes are `wt`, `wn` (m/s), such that the force is the law's at
/// the undisturbed velocity. `law(wt, wn)` gives the law's secant coefficients at relative
/// speeds `wt`, `wn`; `mobility(speed)` the self-mobility (m/s per N) when the kernel's fluid
/// crosses it at `speed`, the undisturbed relative speed (the interpolated one at the first
/// evaluation).
#[inline]
pub fn undisturbed_coefficients(
    wt: f32,
    wn: f32,
    mobility: impl Fn(f32) -> f32,
    law: impl Fn(f32, f32) -> (f32, f32),
) -> (f32, f32) {
    let w = (wt * wt + wn * wn).sqrt();
    let c0 = law(wt, wn);
    let k0 = mobility(w);
    let a1 = amplifications((k0 * c0.0, k0 * c0.1));
    let (ut, un) = (wt * a1.0, wn * a1.1);
    let c1 = law(ut, un);
    let k1 = mobility((ut * ut + un * un).sqrt());
    let a2 = amplifications((k1 * c1.0, k1 * c1.1));
    (
        secant_extrapolation(c0.0, c1.0, a1.0, a2.0) * a2.0,
        secant_extrapolation(c0.1, c1.1, a1.1, a2.1) * a2.1,
    )
}

/// The law's coefficient at the amplification `a2` from its values `c0` at 1 and `c1` at `a1`
/// (the speeds `w`, `a1 w`, `a2 w`) on the secant through them, at most one secant span beyond
/// `a1` (`c1` when the two are within 10⁻⁴ of each other).
#[inline]
fn secant_extrapolation(c0: f32, c1: f32, a1: f32, a2: f32) -> f32 {
    let span = a1 - 1.0;
    if span > 1e-4 {
        c1 + (c1 - c0) * ((a2 - a1) / span).clamp(-1.0, 1.0)
    } else {
        c1
    }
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

    /// The coefficients of the cylinder law at the undisturbed velocity, from two evaluations of
    /// the law and the self-mobility, are within 2% of the converged fixed point
    /// `w∞ = w + K(|w∞|) c(w∞) w∞` (300 sweeps) at Re_d ≥ 0.3 and within 3% in creeping flow, for
    /// a rod whose particles are dx/2 apart (line factors 1–2) on three grids, broadside and
    /// yawed.
    #[test]
    fn two_evaluations_are_within_three_percent_of_the_converged_fixed_point() {
        use crate::coupling::cylinder_drag::{CylinderLaw, CylinderOverrides};
        let (rho, a, len) = (1000.0f32, 5e-4f32, 0.08f32);
        let mut worst = [0.0f32; 2];
        for re in [0.01f32, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0, 1e3, 1e4] {
            let nu = 0.1 * 2.0 * a / re;
            let law = CylinderLaw::new(rho, nu, a, len, CylinderOverrides::default());
            for dx in [0.01f32, 0.005, 0.0025] {
                let mob = SelfMobility::new(rho, nu, dx, len);
                let share = dx / 2.0;
                let c = |ut: f32, un: f32| {
                    let (cp, cn) = law.secant(ut, un);
                    (cp * share, cn * share)
                };
                for line in [1.0f32, 1.5, 2.0] {
                    for f in [0.3f32, 0.6, 1.0] {
                        for yaw in [0.0f32, 0.3, 1.0, 3.0] {
                            let (wn, wt) = (0.1 * f, 0.1 * f * yaw);
                            let got = undisturbed_coefficients(wt, wn, |u| mob.at(line, u), c);
                            let (mut ut, mut un) = (wt, wn);
                            let mut amp = (1.0, 1.0);
                            for _ in 0..300 {
                                let (cp, cn) = c(ut, un);
                                let k = mob.at(line, (ut * ut + un * un).sqrt());
                                amp = amplifications((k * cp, k * cn));
                                (ut, un) = (wt * amp.0, wn * amp.1);
                            }
                            let (cp, cn) = c(ut, un);
                            let want = (cp * amp.0, cn * amp.1);
                            let i = usize::from(re < 0.3);
                            worst[i] = worst[i].max((got.1 / want.1 - 1.0).abs());
                            if wt > 0.0 {
                                worst[i] = worst[i].max((got.0 / want.0 - 1.0).abs());
                            }
                        }
                    }
                }
            }
        }
        eprintln!(
            "worst relative error: Re_d ≥ 0.3 {:.4}, below {:.4}",
            worst[0], worst[1]
        );
        assert!(worst[0] < 0.02 && worst[1] < 0.03, "{worst:?}");
    }

    /// `E₁(b) e^b` by its series below 1 and its continued fraction above.
    fn e1_exp(b: f64) -> f64 {
        if b < 1.0 {
            let (mut e1, mut term) = (-0.577_215_664_901_532_9 - b.ln(), 1.0f64);
            for k in 1..60 {
                term *= -b / k as f64;
                e1 -= term / k as f64;
            }
            e1 * b.exp()
        } else {
            let mut f = 0.0f64;
            for k in (1..=80).rev() {
                f = k as f64 / (1.0 + k as f64 / (b + f));
            }
            1.0 / (b + f)
        }
    }

    /// `Φ(Re_σ)` by quadrature of its integral, `I(a) = ½ e^{a²/2} E₁(a²/2)`, over `c = cos θ`
    /// on a grid refined toward `c = 0` (where `I` has its logarithmic peak).
    fn phi_quadrature(re: f64) -> f64 {
        let n = 20_000;
        let mut sum = 0.0;
        for i in 0..n {
            // c = t², dc = 2t dt, t ∈ (0, 1).
            let t = (i as f64 + 0.5) / n as f64;
            let c = t * t;
            let a = re * c;
            sum += (1.0 - c * c).sqrt() * 0.5 * e1_exp(0.5 * a * a) * 2.0 * t / n as f64;
        }
        4.0 / std::f64::consts::PI * sum
    }

    /// The closed form is the regularized Oseenlet's self-velocity within 1.5% from creeping to
    /// advective kernel Reynolds numbers, and meets both limits: `ln(κ₀/Re_σ)` (Lamb's Oseen
    /// drag) and `√(2π)/Re_σ`.
    #[test]
    fn closed_form_oseenlet_self_velocity_matches_its_integral() {
        for e in -20..=16 {
            let re = 10f64.powf(e as f64 / 8.0);
            let want = phi_quadrature(re);
            let got = oseen_phi_over_x((1.0 / re) as f32) as f64 / re;
            assert!((got / want - 1.0).abs() < 0.015, "Re_σ {re}: {got} vs {want}");
        }
        let re = 1e-3;
        assert!((phi_quadrature(re) - (3.494_23 / re).ln()).abs() < 2e-3);
        assert!(((oseen_phi_over_x(1e-7) as f64) - (2.0 * std::f64::consts::PI).sqrt()).abs() < 1e-4);
    }

    /// The correction is capped: with `K c` beyond the cap the amplification is `1/(1 − MAX_KC)`.
    #[test]
    fn amplification_is_capped() {
        let (_, cn) = undisturbed_coefficients(0.0, 1.0, |_| 10.0, |_, _| (1.0, 1.0));
        assert!((cn - 1.0 / (1.0 - MAX_KC)).abs() < 1e-6);
    }

    /// The solver's kernel has the Gaussian's advective limit `√(2π)/Re_σ` and, in creeping flow,
    /// the logarithm of a kernel [`CREEPING_WIDTH`] times wider, `ln(κ₀/(β Re_σ))`; it never
    /// exceeds the Gaussian's.
    #[test]
    fn kernel_self_velocity_has_the_advective_limit_and_a_wider_creeping_logarithm() {
        let x = 1e-4f32;
        assert!((kernel_phi_over_x(x) / oseen_phi_over_x(x) - 1.0).abs() < 1e-3);
        let x = 1e4f32;
        let want = (KAPPA0 * x / CREEPING_WIDTH).ln();
        assert!(
            (kernel_phi_over_x(x) * x / want - 1.0).abs() < 1e-3,
            "{}",
            kernel_phi_over_x(x) * x
        );
        for e in -20..=20 {
            let x = 10f32.powf(e as f32 / 8.0);
            assert!(kernel_phi_over_x(x) <= oseen_phi_over_x(x) * (1.0 + 1e-6), "x {x}");
            // The closed form with β = creeping_width(x), in f64.
            let (xd, beta) = (x as f64, creeping_width(x) as f64);
            let want =
                (KAPPA0 as f64 * xd / beta).ln_1p() / xd * (3.0 * xd + INERTIAL as f64 * beta) / (3.0 * xd + 1.0);
            assert!((kernel_phi_over_x(x) as f64 / want - 1.0).abs() < 1e-6, "x {x}");
        }
    }
}
