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
    /// `κ₀ pre σ/ν` (s/(kg·m)): the prefactor of [`Self::at`] in the kernel Reynolds number.
    pre_re: f32,
    /// `σ/ν` (s/m): the kernel Reynolds number `Re_σ = y` per unit speed.
    sigma_over_nu: f32,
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
        let pre = 1.0 / (4.0 * std::f32::consts::PI * rho * dx * sigma);
        let sigma_over_nu = if nu > 0.0 { sigma / nu } else { 0.0 };
        Self {
            pre,
            pre_re: KAPPA0 * pre * sigma_over_nu,
            sigma_over_nu,
            nu_over_sigma: nu / sigma,
            floor_speed: if len > 0.0 { nu / len } else { 0.0 },
        }
    }

    /// `K` (m/s per N) of a particle with line factor `share` ([`line_factor`]) at undisturbed
    /// relative speed `speed` (m/s).
    ///
    /// [`kernel_phi_over_x`] over the speed, written in the kernel Reynolds number `y = Re_σ`
    /// (`x = 1/y`) so that its three divisions become two:
    /// `K = share pre κ₀ (σ/ν) N ln(v)/(y (v − 1)(3 + y)(½y² + β₀))`,
    /// `v = 1 ⊕ κ₀(½y² + 1)/(y(½y² + β₀))`, `N = 3(½y² + 1) + (√(2π)/κ₀) y (½y² + β₀)`,
    /// `β₀` = [`CREEPING_WIDTH`] (`ln(v)/(v − 1)` → 1 where `v` rounds to 1). Beyond `Re_σ = 10⁶`
    /// (and without viscosity), where `y⁴` would near the f32 range, the form in `x`.
    #[inline]
    pub fn at(&self, share: f32, speed: f32) -> f32 {
        let u = speed.max(self.floor_speed);
        if u <= 0.0 {
            return 0.0;
        }
        let y = u * self.sigma_over_nu;
        if !(y > 0.0 && y <= 1e6) {
            return share * self.pre / u * kernel_phi_over_x(self.nu_over_sigma / u);
        }
        let h = 0.5 * y * y;
        let (num, den) = (h + CREEPING_WIDTH, h + 1.0);
        let kx = KAPPA0 * den / (y * num);
        let v = 1.0 + kx;
        let n = 3.0 * den + INERTIAL * y * num;
        let (log, arg) = if v > 1.0 { (v.ln(), v - 1.0) } else { (1.0, 1.0) };
        share * self.pre_re * n * log / (y * arg * (3.0 + y) * num)
    }
}

/// The particle's line factor `n_p (s_p/s̄)^½` from its load overlap `share` (`S_p`) and own
/// overlap `own` (`s_p`) along the force, for `kernel` (`s̄`: `(2/3)³` trilinear, `(3/8)³` Peskin).
#[inline]
pub fn line_factor(share: f32, own: f32, kernel: super::Kernel) -> f32 {
    // n_p (s_p/s̄)^½ = (S_p/s_p)(s_p/s̄)^½ = S_p/(s_p s̄)^½.
    if own > 0.0 {
        share / (own * mean_own(kernel)).sqrt()
    } else {
        0.0
    }
}

/// The kernel's mean own overlap `s̄ = Σ_f w_f²` per component.
#[inline]
fn mean_own(kernel: super::Kernel) -> f32 {
    match kernel {
        super::Kernel::Trilinear => 8.0 / 27.0,
        super::Kernel::Peskin4 => 27.0 / 512.0,
    }
}

/// [`line_factor`] along the relative velocity `w`: the per-component overlaps `share`, `own`
/// weighted by the direction weights `q_a = w_a²/|w|²` (a third each when `|w|` is below
/// 10⁻¹⁵ m/s), `Σ q_a S_a/(Σ q_a s_a s̄)^½ = Σ w_a² S_a/(|w|² Σ w_a² s_a s̄)^½`: one division
/// and one square root.
#[inline]
pub fn line_factor_along(w: [f32; 3], share: [f32; 3], own: [f32; 3], kernel: super::Kernel) -> f32 {
    let mut q = w.map(|x| x * x);
    let mut ww = q[0] + q[1] + q[2];
    if !(ww > 1e-30) {
        (q, ww) = ([1.0; 3], 3.0);
    }
    let s = q[0] * share[0] + q[1] * share[1] + q[2] * share[2];
    let o = q[0] * own[0] + q[1] * own[1] + q[2] * own[2];
    if o > 0.0 {
        s / (ww * o * mean_own(kernel)).sqrt()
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
/// evaluation). The two sweeps are [`first_sweep`] and [`second_sweep`].
#[inline]
pub fn undisturbed_coefficients(
    wt: f32,
    wn: f32,
    mobility: impl Fn(f32) -> f32,
    law: impl Fn(f32, f32) -> (f32, f32),
) -> (f32, f32) {
    let c0 = law(wt, wn);
    let a1 = first_sweep(c0, mobility((wt * wt + wn * wn).sqrt()));
    let (ut, un) = (wt * a1.0, wn * a1.1);
    let c1 = law(ut, un);
    second_sweep(c0, c1, a1, mobility((ut * ut + un * un).sqrt()))
}

/// The first sweep's amplifications `a₁ = 1/(1 − K c)` from the law's coefficients `c0` and the
/// self-mobility `k0` at the interpolated relative velocity `w`; the second sweep evaluates both
/// at `a₁ w` (per component).
#[inline]
pub fn first_sweep(c0: (f32, f32), k0: f32) -> (f32, f32) {
    amplifications((k0 * c0.0, k0 * c0.1))
}

/// The coefficients acting on `w` from the law's `c0` at `w` and `c1` at `a₁ w`, and the
/// self-mobility `k1` at `a₁ w`: the second amplifications `a₂`, with the law at `a₂ w` taken on
/// the secant through its two values, at most one secant span beyond `a₁`.
#[inline]
pub fn second_sweep(c0: (f32, f32), c1: (f32, f32), a1: (f32, f32), k1: f32) -> (f32, f32) {
    // The second amplifications `1/(1 − K c)` and the secant fractions `1/(a₁ − 1)` share one
    // division (a span at or below 10⁻⁴ enters as 1 and is not used).
    let (p, q) = (
        1.0 - (k1 * c1.0).clamp(0.0, MAX_KC),
        1.0 - (k1 * c1.1).clamp(0.0, MAX_KC),
    );
    let spans = (a1.0 - 1.0, a1.1 - 1.0);
    let used = |s: f32| if s > SECANT_MIN_SPAN { s } else { 1.0 };
    let (st, sn) = (used(spans.0), used(spans.1));
    let z = 1.0 / (p * q * st * sn);
    let a2 = (q * st * sn * z, p * st * sn * z);
    let inv_span = (p * q * sn * z, p * q * st * z);
    let secant = |c0: f32, c1: f32, a1: f32, a2: f32, span: f32, inv: f32| {
        if span > SECANT_MIN_SPAN {
            c1 + (c1 - c0) * ((a2 - a1) * inv).clamp(-1.0, 1.0)
        } else {
            c1
        }
    };
    (
        secant(c0.0, c1.0, a1.0, a2.0, spans.0, inv_span.0) * a2.0,
        secant(c0.1, c1.1, a1.1, a2.1, spans.1, inv_span.1) * a2.1,
    )
}

/// At or below this secant span `a₁ − 1` the law at the second estimate is taken as it is (the
/// two estimates within 10⁻⁴ of each other).
const SECANT_MIN_SPAN: f32 = 1e-4;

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

    /// The self-mobility written in the kernel Reynolds number is the closed form
    /// [`kernel_phi_over_x`] over the speed, `K = share·Φ(x)/(x·4πρ dx σ U)`, within 10⁻⁵ from
    /// creeping (`Re_σ` = 10⁻⁶, below the fiber-length floor) to advective (`Re_σ` = 10⁸).
    #[test]
    fn self_mobility_is_the_closed_form_over_the_speed() {
        let (rho, dx, len) = (1000.0f32, 0.01f32, 0.1f32);
        let sigma = SIGMA_OVER_DX * dx;
        for nu in [1e-6f32, 1e-4, 1e-2] {
            let mob = SelfMobility::new(rho, nu, dx, len);
            let mut speed = 1e-6 * nu / sigma;
            while speed < 1e8 * nu / sigma {
                let u = speed.max(nu / len) as f64;
                let x = nu as f64 / (sigma as f64 * u);
                let want = 1.5 * kernel_phi_over_x(x as f32) as f64
                    / (4.0 * std::f64::consts::PI * rho as f64 * dx as f64 * sigma as f64 * u);
                let got = mob.at(1.5, speed) as f64;
                assert!((got / want - 1.0).abs() < 1e-5, "ν {nu} U {speed}: {got} vs {want}");
                speed *= 1.37;
            }
        }
        assert_eq!(SelfMobility::new(rho, 1e-6, dx, 0.0).at(1.0, 0.0), 0.0);
    }

    /// The line factor along `w` is [`line_factor`] of the overlaps weighted by `w_a²/|w|²`
    /// (a third each at `w = 0`).
    #[test]
    fn line_factor_along_weights_the_components_by_the_direction() {
        let (share, own) = ([0.9f32, 0.5, 0.7], [0.3f32, 0.25, 0.28]);
        for w in [[0.3f32, -0.1, 0.02], [0.0, 0.0, 2.0], [1e-3, 1e-3, -1e-3], [0.0; 3]] {
            let ww: f32 = w.iter().map(|x| x * x).sum();
            let q = if ww > 0.0 {
                w.map(|x| x * x / ww)
            } else {
                [1.0 / 3.0; 3]
            };
            let along = |v: [f32; 3]| q[0] * v[0] + q[1] * v[1] + q[2] * v[2];
            let want = line_factor(along(share), along(own), crate::coupling::Kernel::Trilinear);
            let got = line_factor_along(w, share, own, crate::coupling::Kernel::Trilinear);
            assert!((got / want - 1.0).abs() < 1e-6, "{w:?}: {got} vs {want}");
        }
        // Along z alone: S_z/(s_z s̄)^½.
        let got = line_factor_along([0.0, 0.0, 1.0], share, own, crate::coupling::Kernel::Trilinear);
        assert!((got - 0.7 / (0.28f32 * 8.0 / 27.0).sqrt()).abs() < 1e-6);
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
