//! Drag of a circular cylinder from creeping flow to Re ~ 10⁵, by the independence principle.
//!
//! A unit length of fiber of diameter `d = 2a` moving with relative velocity `w = u − v` (fluid
//! minus fiber) is split into its components along the local tangent, `w_t = (w·t) t`, and normal
//! to it, `w_n = w − w_t`; each feels the drag of its own Reynolds number `Re = |w_·| d/ν`
//! (the independence principle of yawed cylinders, Sears 1948; Hoerner 1965, ch. 3):
//! - normal: `f_n = ½ ρ C_n(Re_n) d |w_n| w_n`, with `C_n` the larger of two published results for
//!   a circular cylinder in cross flow:
//!   - White's correlation `C_n = 1 + 10 Re_n^(−2/3)` (White, *Viscous Fluid Flow*, 3rd ed. 2006,
//!     eq. 3-225; within ~10% of the measured drag for 1 ≤ Re ≤ 2·10⁵, below the drag crisis);
//!   - below Re_n = 1, the Oseen drag with its second-order term, Kaplun's (1957) matched
//!     expansion `C_n = (8π/Re) ε (1 − 0.87 ε²)`, `ε = 1/(½ − γ + ln(8/Re)) = 1/(2.002 − ln Re)`
//!     (Kaplun, *J. Math. Mech.* 6, 595–603; Van Dyke, *Perturbation Methods*, §8.6), whose
//!     leading term is Lamb's (1911) `8π/(Re (2.002 − ln Re))` and which stays within 5% of it
//!     for Re ≤ 0.1.
//!
//!   The two cross at Re_n ≈ 0.38, where they differ in slope only (no jump); below it the law is
//!   Kaplun's, above it White's, and `C_n` falls monotonically with Re throughout. White's formula
//!   alone would be 19% under Lamb at Re = 0.1; Kaplun's alone turns down and vanishes at
//!   Re ≈ 2.9;
//! - tangential: `f_t = ½ ρ C_t(Re_t) d |w_t| w_t` with the laminar skin friction of Blasius'
//!   boundary layer (Blasius 1908; Schlichting, *Boundary-Layer Theory*, eq. 7.35) taken over the
//!   circumference, `C_t = π · 1.328 / √(Re_t · L/d)` (mean skin friction over the length `L`,
//!   transverse curvature neglected).
//!
//! At low Reynolds number each force per unit length is floored by the creeping-flow law of the
//! finite fiber, Cox's slender-body coefficients `ξ⊥, ξ∥` ([`super::drag_laws::cox1970`]), in which
//! the drag becomes linear in `w`: `f_n = max(½ρ C_n d |w_n|, ξ⊥) w_n`, and the same along the axis.
//! Across the axis this is where the Oseen length `ν/|w_n|` outgrows the fiber: Lamb's logarithm
//! `ln(7.4 ν/(|w_n| d))` and Cox's `ln(2L/a) + ½` are the same cut-off of the Stokes paradox, by
//! the Oseen length and by the fiber's length (the two limits of Khayat & Cox 1989, *J. Fluid
//! Mech.* 209, 435–462), and the larger drag of the two holds. Both branches are continuous in
//! `|w|`, so the law meets the Stokes limit without a jump: for L/a = 100 the normal branches
//! cross at Re_n ≈ 0.03 (an Oseen length `ν/|w_n|` of ~¾L), the tangential ones at Re_t ≈ 20.
//!
//! Optional constant `C_n`, `C_t` overrides (users who know their C_d) replace the correlations
//! above the same creeping-flow floor.
//!
//! # Linearization over a step
//! The drag is nonlinear in `w`. The coupler freezes each particle's *secant* coefficient
//! `c = |f|/|w|` (kg/s, for its length share) at the start of the step, from the relative velocity
//! it interpolates then, and relaxes `w` exactly under that constant `c` ([`super`]): the update stays
//! the exact, monotone two-body relaxation for any `c·dt/m`, and at a steady state (`w` constant)
//! the force is exactly the law's. Over a step in which `|w|` falls, the frozen `c` is the largest
//! secant of the step, so the transient approaches the terminal state slightly faster than the
//! continuous quadratic law would, never past it.

use super::drag_laws::cox1970;
use super::fast_math;

/// Optional constant coefficients replacing the correlations (dimensionless, on the diameter).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CylinderOverrides {
    /// Normal drag coefficient C_n; `None`: Kaplun's Oseen drag below Re ≈ 0.38, White's
    /// `1 + 10 Re^(−2/3)` above.
    pub normal: Option<f32>,
    /// Tangential (skin-friction) coefficient C_t; `None`: the laminar Blasius value.
    pub tangential: Option<f32>,
}

/// White's (2006) normal drag coefficient of a circular cylinder at Reynolds number `re` (on the
/// diameter).
#[inline]
pub fn white_normal_cd(re: f32) -> f32 {
    1.0 + 10.0 * re.powf(-2.0 / 3.0)
}

/// `½ − γ + ln 8`: the constant of Lamb's and Kaplun's Oseen drag, `ε = 1/(OSEEN_CONST − ln Re)`.
const OSEEN_CONST: f32 = 2.002_226;
/// Kaplun's second-order coefficient, `C_n = (8π/Re) ε (1 − KAPLUN_2 ε²)`.
const KAPLUN_2: f32 = 0.87;
/// Above this Reynolds number the Oseen branch is not evaluated (it is below White's there, and
/// vanishes at Re ≈ 2.9).
const OSEEN_MAX_RE: f32 = 1.0;

/// Kaplun's (1957) Oseen drag coefficient of a circular cylinder at Reynolds number `re < 2.9`
/// (on the diameter), `(8π/Re) ε (1 − 0.87 ε²)`, `ε = 1/(2.002 − ln Re)`.
#[inline]
pub fn kaplun_normal_cd(re: f32) -> f32 {
    let eps = 1.0 / (OSEEN_CONST - re.ln());
    8.0 * std::f32::consts::PI / re * eps * (1.0 - KAPLUN_2 * eps * eps)
}

/// The law's normal drag coefficient at Reynolds number `re` (on the diameter), without the
/// slender-body floor: Kaplun's below Re ≈ 0.38, White's above.
#[inline]
pub fn normal_cd(re: f32) -> f32 {
    let white = white_normal_cd(re);
    if re < OSEEN_MAX_RE {
        white.max(kaplun_normal_cd(re))
    } else {
        white
    }
}

/// Laminar tangential skin-friction coefficient (on the diameter) at `re` (on the diameter) of a
/// fiber `len_over_d` diameters long.
#[inline]
pub fn blasius_tangential_ct(re: f32, len_over_d: f32) -> f32 {
    std::f32::consts::PI * 1.328 / (re * len_over_d).sqrt()
}

/// Below this Reynolds number Kaplun's drag exceeds White's by ≥ 2.6% (they cross at 0.382).
const KAPLUN_ONLY_RE: f32 = 0.3;
/// Above this Reynolds number White's drag exceeds Kaplun's by ≥ 2.7%.
const WHITE_ONLY_RE: f32 = 0.5;

/// The law for one fiber, with what does not depend on the relative velocity computed once
/// (Cox's floor, whose logarithm is the fiber's, and the speeds that delimit the branches, so that
/// a particle evaluates only the transcendental functions of the branch that wins).
#[derive(Clone, Copy, Debug)]
pub struct CylinderLaw {
    xi_par: f32,
    xi_perp: f32,
    /// ½ρd, or ½ρ C_n d with a normal override.
    half_rho_d_n: f32,
    /// 5 ρ (ν² d)^(1/3) (White's viscous part), 0 with a normal override.
    white_visc: f32,
    /// `d/ν` (s/m): the normal Reynolds number per unit speed, 0 with a normal override (no
    /// Oseen branch).
    re_per_speed: f32,
    /// 4πμ: Kaplun's drag per unit length and speed is `4πμ ε (1 − 0.87 ε²)`.
    four_pi_mu: f32,
    /// With a tangential override: ½ρ C_t d (× |w_t|); else 0.664 π ρ d √(ν/L) (× √|w_t|).
    tangential: f32,
    tangential_override: bool,
    /// Normal speeds (m/s) below which the slender-body floor wins (both correlations under it,
    /// with margin), below which Kaplun's wins, and above which White's does.
    floor_below: f32,
    kaplun_below: f32,
    white_above: f32,
    /// Tangential speed (m/s) below which the slender-body floor wins (with margin).
    tangential_floor_below: f32,
}

impl CylinderLaw {
    /// The law of a fiber of radius `a` and length `len` (m) in fluid of density `rho` and
    /// kinematic viscosity `nu`.
    #[inline]
    pub fn new(rho: f32, nu: f32, a: f32, len: f32, over: CylinderOverrides) -> Self {
        let d = 2.0 * a;
        let (xi_par, xi_perp) = cox1970(rho * nu, a, len);
        // ½ρ C d |w| with C written out so that |w| → 0 has no 0·∞: for White's law
        // ½ρ d |w| + 5 ρ ν^(2/3) d^(1/3) |w|^(1/3); for Blasius' 0.664 π ρ d √(ν |w|/L).
        let (half_rho_d_n, white_visc) = match over.normal {
            Some(cn) => (0.5 * rho * cn * d, 0.0),
            None if nu > 0.0 => (0.5 * rho * d, 5.0 * rho * (nu * nu * d).cbrt()),
            None => (0.5 * rho * d, 0.0),
        };
        let re_per_speed = if over.normal.is_none() && nu > 0.0 { d / nu } else { 0.0 };
        let (tangential, tangential_override) = match over.tangential {
            Some(ct) => (0.5 * rho * ct * d, true),
            None if len > 0.0 => (0.664 * std::f32::consts::PI * rho * d * (nu / len).sqrt(), false),
            None => (0.0, false),
        };
        let four_pi_mu = 4.0 * std::f32::consts::PI * rho * nu;
        let (mut floor_below, mut kaplun_below, mut white_above) = (0.0, 0.0, 0.0);
        if re_per_speed > 0.0 && four_pi_mu > 0.0 {
            // Kaplun's 4πμ ε (1 − 0.87ε²) < 4πμ ε < ξ⊥ where ε < ξ⊥/(4πμ), i.e. below
            // Re = exp(2.002 − 4πμ/ξ⊥); there White's is under Kaplun's too (Re < 0.3).
            let floor_re = (OSEEN_CONST - four_pi_mu / xi_perp).exp() * 0.99;
            floor_below = floor_re.min(KAPLUN_ONLY_RE) / re_per_speed;
            kaplun_below = KAPLUN_ONLY_RE / re_per_speed;
            white_above = WHITE_ONLY_RE / re_per_speed;
        }
        let tangential_floor_below = if tangential_override {
            0.0
        } else if tangential > 0.0 {
            let r = xi_par / tangential;
            0.999 * r * r
        } else {
            f32::INFINITY
        };
        Self {
            xi_par,
            xi_perp,
            half_rho_d_n,
            white_visc,
            re_per_speed,
            four_pi_mu,
            tangential,
            tangential_override,
            floor_below,
            kaplun_below,
            white_above,
            tangential_floor_below,
        }
    }

    /// White's `½ρ C_n d |w_n|` at normal speed `wn`.
    #[inline]
    fn white(&self, wn: f32) -> f32 {
        self.half_rho_d_n * wn
            + if self.white_visc > 0.0 {
                self.white_visc * fast_math::cbrt(wn)
            } else {
                0.0
            }
    }

    /// Kaplun's `½ρ C_n d |w_n| = 4πμ ε (1 − 0.87 ε²)` at normal speed `wn` (Re below 1).
    #[inline]
    fn kaplun(&self, wn: f32) -> f32 {
        let eps = 1.0 / (OSEEN_CONST - (self.re_per_speed * wn).ln());
        self.four_pi_mu * eps * (1.0 - KAPLUN_2 * eps * eps)
    }

    /// Secant coefficients `(c∥, c⊥)` per unit length (kg/(m·s)) at tangential and normal
    /// relative speeds `wt`, `wn` (m/s): the force per unit length is `c∥ w_t + c⊥ w_n`.
    #[inline(always)]
    pub fn secant(&self, wt: f32, wn: f32) -> (f32, f32) {
        let inertial_n = if self.re_per_speed <= 0.0 || wn >= self.white_above {
            self.white(wn)
        } else if wn < self.floor_below {
            0.0
        } else if wn < self.kaplun_below {
            self.kaplun(wn)
        } else {
            self.white(wn).max(self.kaplun(wn))
        };
        let inertial_t = if self.tangential_override {
            self.tangential * wt
        } else if wt < self.tangential_floor_below {
            0.0
        } else {
            self.tangential * wt.sqrt()
        };
        (inertial_t.max(self.xi_par), inertial_n.max(self.xi_perp))
    }

    /// [`Self::secant`] evaluating every branch (the reference the branch selection must equal).
    #[cfg(test)]
    fn secant_all_branches(&self, wt: f32, wn: f32) -> (f32, f32) {
        let mut inertial_n = self.white(wn);
        let re_n = self.re_per_speed * wn;
        if re_n < OSEEN_MAX_RE && re_n > 0.0 {
            inertial_n = inertial_n.max(self.kaplun(wn));
        }
        let inertial_t = if self.tangential_override {
            self.tangential * wt
        } else {
            self.tangential * wt.sqrt()
        };
        (inertial_t.max(self.xi_par), inertial_n.max(self.xi_perp))
    }
}

/// Secant drag coefficients `(c∥, c⊥)` per unit length (kg/(m·s)): the force per unit length is
/// `c∥ w_t + c⊥ w_n`, for tangential and normal relative speeds `wt`, `wn` (m/s), fluid density
/// `rho`, kinematic viscosity `nu`, fiber radius `a` and length `len` (m).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn secant_per_length(rho: f32, nu: f32, a: f32, len: f32, wt: f32, wn: f32, over: CylinderOverrides) -> (f32, f32) {
    CylinderLaw::new(rho, nu, a, len, over).secant(wt, wn)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The written-out coefficients equal ½ρ C d |w| with the published C at finite Re.
    #[test]
    fn secant_coefficients_equal_half_rho_c_d_w_of_the_correlations() {
        let (rho, nu, a, len) = (1000.0f32, 1e-6f32, 1e-3f32, 0.1f32);
        let d = 2.0 * a;
        for re in [10.0f32, 100.0, 1000.0, 1e4, 1e5] {
            let w = re * nu / d;
            let (cp, cn) = secant_per_length(rho, nu, a, len, w, w, CylinderOverrides::default());
            let want_n = 0.5 * rho * white_normal_cd(re) * d * w;
            let want_t = 0.5 * rho * blasius_tangential_ct(re, len / d) * d * w;
            assert!((cn / want_n - 1.0).abs() < 1e-5, "Re {re}: {cn} vs {want_n}");
            // (Below Re_t ≈ 20 the tangential drag is the slender-body floor.)
            if re >= 100.0 {
                assert!((cp / want_t - 1.0).abs() < 1e-5, "Re {re}: {cp} vs {want_t}");
            }
        }
        // White's value at Re = 100 and 1e4 (1.464, 1.022) are those of the published formula.
        assert!((white_normal_cd(100.0) - 1.4642).abs() < 1e-3);
        assert!((white_normal_cd(1e4) - 1.0215).abs() < 1e-3);
    }

    /// At Re → 0 the law is Cox's slender-body drag; the branches meet continuously.
    #[test]
    fn creeping_limit_is_the_slender_body_law_without_a_jump() {
        let (rho, nu, a, len) = (1000.0f32, 1e-6f32, 1e-3f32, 0.1f32);
        let (xp, xn) = cox1970(rho * nu, a, len);
        let (cp, cn) = secant_per_length(rho, nu, a, len, 1e-9, 1e-9, CylinderOverrides::default());
        assert_eq!((cp, cn), (xp, xn));
        // Sweep |w| over 8 decades in 0.1% steps: the coefficient never jumps by more than the
        // smooth change of the step (≤ 0.1%).
        let mut prev = secant_per_length(rho, nu, a, len, 1e-9, 1e-9, CylinderOverrides::default());
        let mut w = 1e-9f32;
        while w < 10.0 {
            w *= 1.001;
            let c = secant_per_length(rho, nu, a, len, w, w, CylinderOverrides::default());
            assert!(
                (c.0 / prev.0 - 1.0).abs() < 1.1e-3 && (c.1 / prev.1 - 1.0).abs() < 1.1e-3,
                "jump at {w}"
            );
            prev = c;
        }
    }

    /// Below Re ≈ 0.38 the normal coefficient is the Oseen drag: Kaplun's value, within 5% of
    /// Lamb's `8π/(Re (2.002 − ln Re))` at Re ≤ 0.1 and closer the lower Re; above it White's.
    #[test]
    fn normal_coefficient_is_the_oseen_drag_in_creeping_flow_and_whites_above() {
        let lamb = |re: f32| 8.0 * std::f32::consts::PI / (re * (2.002_226 - re.ln()));
        // Kaplun's published values, (8π/Re) ε (1 − 0.87 ε²): 55.64 at Re 0.1, 372.8 at 0.01.
        assert!((normal_cd(0.1) - 55.64).abs() < 0.05, "{}", normal_cd(0.1));
        assert!((normal_cd(0.01) - 372.8).abs() < 0.3, "{}", normal_cd(0.01));
        for (re, bound) in [(0.1f32, 0.05f32), (0.01, 0.021), (1e-3, 0.012)] {
            assert!((normal_cd(re) / lamb(re) - 1.0).abs() < bound, "Re {re}");
            assert!(normal_cd(re) > 1.15 * white_normal_cd(re), "Re {re}");
        }
        for re in [0.5f32, 1.0, 5.0, 100.0] {
            assert_eq!(normal_cd(re), white_normal_cd(re));
        }
        // The secant coefficient of a long fiber (no slender-body floor) is ½ρ C_n d |w|.
        let (rho, nu, a, len) = (1000.0f32, 1e-4f32, 5e-4f32, 100.0f32);
        for re in [0.05f32, 0.2, 0.6] {
            let w = re * nu / (2.0 * a);
            let (_, cn) = secant_per_length(rho, nu, a, len, 0.0, w, CylinderOverrides::default());
            let want = 0.5 * rho * normal_cd(re) * 2.0 * a * w;
            assert!((cn / want - 1.0).abs() < 1e-4, "Re {re}: {cn} vs {want}");
        }
    }

    /// The normal coefficient falls monotonically with Re and has no jump from Re 10⁻⁴ to 10⁵.
    #[test]
    fn normal_coefficient_falls_monotonically_without_a_jump() {
        let mut re = 1e-4f32;
        let mut prev = normal_cd(re);
        while re < 1e5 {
            re *= 1.001;
            let c = normal_cd(re);
            assert!(c < prev, "rises at Re {re}");
            // A 0.1% step in Re changes C_n by at most 0.1% (its local slope is ≥ −1 in log-log).
            assert!(c / prev > 1.0 - 1.1e-3, "jump at Re {re}: {prev} → {c}");
            prev = c;
        }
    }

    /// Evaluating only the winning branch gives bitwise the coefficients of evaluating all of
    /// them, for fibers from stubby to long, thin to thick, with and without overrides.
    #[test]
    fn branch_selection_is_bitwise_the_full_evaluation() {
        let overs = [
            CylinderOverrides::default(),
            CylinderOverrides {
                normal: Some(1.2),
                tangential: None,
            },
            CylinderOverrides {
                normal: None,
                tangential: Some(0.01),
            },
        ];
        for (nu, a, len) in [
            (1e-6f32, 1e-3f32, 0.1f32),
            (1e-4, 2.5e-4, 0.25),
            (1e-3, 5e-3, 0.02),
            (1e-5, 1e-4, 5.0),
        ] {
            for over in overs {
                let law = CylinderLaw::new(1000.0, nu, a, len, over);
                let mut w = 1e-9f32;
                while w < 100.0 {
                    assert_eq!(
                        law.secant(w, w),
                        law.secant_all_branches(w, w),
                        "ν {nu} a {a} L {len} w {w}"
                    );
                    assert_eq!(law.secant(0.0, w), law.secant_all_branches(0.0, w));
                    w *= 1.0003;
                }
            }
        }
    }
}
