//! Contact response: projection of the non-penetration constraints with Coulomb friction
//! (Müller et al. 2007, "Position based dynamics"; friction as in Macklin et al. 2014, "Unified
//! particle physics for real-time applications", §6.1), run on the positions the integrator
//! produced. Each constraint's correction is an impulse (× dt) `λ` on its particles; the
//! compliance `w` that turns impulses into displacements is `1/m` for the projection response and
//! the diagonal of the implicit matrix's inverse for the implicit one ([`super::implicit`]); the
//! equations below are written for `w = 1/m`.
//!
//! - A fiber pair constraint between capsule axes `(x_a, x_b)` and `(x_c, x_d)` with closest
//!   parameters `(s, t)` is `C = |p − q| − D ≥ 0`, `p = (1−s)x_a + s x_b`, `q = (1−t)x_c + t x_d`,
//!   `D = r₁ + r₂ + thickness`. Its gradients are `±g_k n`, `g = (1−s, s, 1−t, t)`; the correction
//!   of particle `k` is `w_k g_k λ n` with `λ = −C / Σ w_k g_k²`, `w = 1/m` (0 for a prescribed
//!   particle). Since the gradient weights sum to one on each side, `Σ m_k Δx_k = 0`: fiber–fiber
//!   contacts exchange equal and opposite impulses and conserve the fibers' momentum.
//! - Friction: the relative tangential displacement `Δ_t` of `p` and `q` over the (sub)step is
//!   removed entirely when the tangential impulse this takes is at most `μ·λ` (static) and otherwise
//!   reduced by the impulse `μ·λ` (kinetic): with `w = 1/m`, removed when `|Δ_t| ≤ μ·d` (`d` the
//!   normal correction), else reduced by `μ·d`, distributed with the same weights. For a particle resting under gravity this
//!   is exactly Coulomb's law: the normal correction is `g_n dt²`, the tangential reduction `μ g_n dt²`,
//!   so the sliding acceleration is `g_t − μ g_n` (`tests/fibers_contact_friction.rs`). Static and
//!   kinetic coefficients are equal. μ of a pair is the geometric mean of its two sides' μ.
//! - Walls and obstacles: per particle, the signed distance `d` to a non-periodic domain wall or an
//!   obstacle is kept at `≥ r + thickness`; the obstacle is fixed (infinite mass).
//!
//! Corrections only remove approach and tangential velocity (no restitution): with `w = 1/m` the
//! stage never raises the kinetic energy (`tests/fibers_contact_momentum.rs`), though its
//! displacements store elastic energy in stiff fibers; the implicit compliance removes that.

use super::capsule::{closest_parameters, lerp};
use super::implicit::{ImplicitWorkspace, Setup};
use crate::fibers::{dot, norm, sub};
use crate::grid::Obstacle;

/// The particle arrays the projection reads and corrects.
pub(crate) struct Particles<'a> {
    /// Current (predicted) positions, corrected in place.
    pub cur: &'a mut [[f32; 3]],
    /// Sum of the predicted corrections so far.
    pub delta: &'a mut [[f32; 3]],
    /// Sum of the constraint impulses × dt (kg·m) applied so far: what reaches the fibers.
    pub imp: &'a mut [[f32; 3]],
    /// Positions at the start of the contact substep (for friction).
    pub prev: &'a [[f32; 3]],
    /// Per particle, the symmetric 3×3 compliance `C` (1/kg: displacement per impulse × dt) as
    /// `[xx, yy, zz, xy, xz, yz]`; `I/m` for the projection response, the diagonal block of the
    /// implicit matrix's inverse for the implicit one, 0 for prescribed particles.
    pub comp: &'a mut [[f32; 6]],
    /// Inverse masses (1/kg), 0 for prescribed particles: the compliance of surface contacts,
    /// which act on many particles of a fiber at once (a fiber lying on the floor), where the
    /// particles' own blocks of `A⁻¹` would overshoot many times over.
    pub inv_mass: &'a [f32],
    /// Per particle, the compliance block coupling it to the next particle of its fiber
    /// (row-major), for the implicit response; `None` (no coupling) for `C = I/m`.
    pub next: Option<&'a mut [[f32; 9]]>,
    /// With the implicit response, the fibers' factors, computed for a fiber when a capsule pair
    /// on it is first found in contact (its blocks of `comp` and `next` are written then).
    pub lazy: Option<Lazy<'a>>,
    /// Radius (m) and friction coefficient of each particle's fiber.
    pub radius: &'a [f32],
    pub mu: &'a [f32],
    /// Per constraint (pairs, then surfaces), the friction impulse its normal impulses allow and
    /// friction has not used yet in this step: Coulomb's bound holds for the step's sums.
    pub budget: &'a mut [f32],
    /// While `logging`, every constraint that applies an impulse is appended to `log`.
    pub log: &'a mut Vec<Applied>,
    pub logging: bool,
    /// Per particle, set when a constraint on it is found within the contact distance.
    pub touched: &'a mut [bool],
    /// Per particle, a bound on the path length `cur` has travelled (m), raised by every shift:
    /// a constraint whose particles moved less than its gap since it was tested is still apart.
    pub moved: &'a mut [f32],
    /// While `track`, every particle a correction moves is appended to `shifted`.
    pub shifted: &'a mut Vec<u32>,
    pub track: bool,
}

/// The implicit response's factors, made when first needed.
pub(crate) struct Lazy<'a> {
    pub ws: &'a mut ImplicitWorkspace,
    pub setup: Setup<'a>,
    pub inv_mass: &'a [f32],
    /// Each particle's fiber.
    pub fiber_of: &'a [u32],
}

/// A constraint that applied a normal impulse: its particles, their weights on the two sides
/// (the second side's are 0 for a fixed surface) and its normal.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Applied {
    pub idx: [usize; 4],
    pub g: [f32; 4],
    pub n: [f32; 3],
}

impl Applied {
    /// The relative displacement of the two sides' points along the normal for the particle
    /// displacements `d(i)`.
    #[inline]
    pub fn normal_motion(&self, d: impl Fn(usize) -> [f32; 3]) -> f32 {
        let sign = [1.0, 1.0, -1.0, -1.0];
        (0..4)
            .filter(|&k| self.g[k] != 0.0)
            .map(|k| sign[k] * self.g[k] * dot(d(self.idx[k]), self.n))
            .sum()
    }
}

impl Particles<'_> {
    /// Make the compliances of particle `i`'s fiber current (see [`Lazy`]).
    #[inline]
    fn ready(&mut self, i: usize) {
        if let (Some(l), Some(next)) = (self.lazy.as_mut(), self.next.as_deref_mut()) {
            l.ws.ensure(&l.setup, l.inv_mass, l.fiber_of[i] as usize, self.comp, next);
        }
    }
    #[inline]
    fn shift(&mut self, i: usize, s: f32, v: [f32; 3]) {
        // `v` is a unit vector.
        self.moved[i] += s.abs();
        if self.track {
            self.shifted.push(i as u32);
        }
        for a in 0..3 {
            let d = s * v[a];
            self.cur[i][a] += d;
            self.delta[i][a] += d;
        }
    }
    #[inline]
    fn push(&mut self, i: usize, s: f32, v: [f32; 3]) {
        for a in 0..3 {
            self.imp[i][a] += s * v[a];
        }
    }
    /// `uᵀ C_i u`.
    #[inline]
    fn along(&self, i: usize, u: [f32; 3]) -> f32 {
        let c = &self.comp[i];
        let d = c[0] * u[0] * u[0] + c[1] * u[1] * u[1] + c[2] * u[2] * u[2];
        (d + 2.0 * (c[3] * u[0] * u[1] + c[4] * u[0] * u[2] + c[5] * u[1] * u[2])).max(0.0)
    }
    /// `uᵀ C_{a,a+1} u` for a segment `(a, b)` with `b = a + 1`, else 0.
    #[inline]
    fn across(&self, a: usize, b: usize, u: [f32; 3]) -> f32 {
        match self.next {
            Some(ref next) if b == a + 1 => {
                let c = &next[a];
                (0..3)
                    .map(|p| u[p] * (0..3).map(|q| c[3 * p + q] * u[q]).sum::<f32>())
                    .sum()
            }
            _ => 0.0,
        }
    }
    /// Impulse `λ` (× dt) along `u` at the points `g`-interpolated on `idx` (`sign` +1 on the
    /// first side, −1 on the second): each side's particles get `±g_k λ u` as impulse and, as the
    /// predicted displacement, `±(g_k w_k + g_l w_kl) λ u` with `w = uᵀ C u`, `x` the side's
    /// cross compliances.
    #[inline]
    fn apply(&mut self, idx: [usize; 4], g: [f32; 4], w: [f32; 4], x: [f32; 2], lambda: f32, u: [f32; 3]) {
        let sign = [1.0, 1.0, -1.0, -1.0];
        for k in 0..4 {
            let l = k ^ 1;
            let disp = g[k] * w[k] + g[l] * x[k / 2];
            self.shift(idx[k], sign[k] * disp * lambda, u);
            self.push(idx[k], sign[k] * g[k] * lambda, u);
        }
    }
    /// Compliance of the relative displacement of the two interpolated points along `u`.
    #[inline]
    fn pair_compliance(&self, g: [f32; 4], w: [f32; 4], x: [f32; 2]) -> f32 {
        let side = |k: usize| g[k] * g[k] * w[k] + g[k + 1] * g[k + 1] * w[k + 1] + 2.0 * g[k] * g[k + 1] * x[k / 2];
        // Near a prescribed particle the free particle's weight `g` is small and the exact
        // correction unbounded: the compliance is floored at a quarter of the largest one, so no
        // particle moves more than 4× the depth (a residual overlap is left there).
        let wmax = w.iter().copied().fold(0.0f32, f32::max);
        (side(0) + side(2)).max(0.25 * wmax)
    }
}

/// What the projection of one constraint found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Touch {
    /// Within the contact distance: projected.
    Contact,
    /// Apart, by this gap (m) beyond the contact distance; nothing changed.
    Apart(f32),
}

/// Project the capsule pair `(a, b)`–`(c, d)` (particle indices), constraint `id`.
#[inline(always)]
pub(crate) fn project_pair(p: &mut Particles, id: usize, seg1: [usize; 2], seg2: [usize; 2], thickness: f32) -> Touch {
    let [a, b] = seg1;
    let [c, d] = seg2;
    let (s, t) = closest_parameters(p.cur[a], p.cur[b], p.cur[c], p.cur[d]);
    let pa = lerp(p.cur[a], p.cur[b], s);
    let pc = lerp(p.cur[c], p.cur[d], t);
    let rsum = p.radius[a] + p.radius[c];
    let dist_to = rsum + thickness;
    let mut dv = sub(pa, pc);
    let mut dist = norm(dv);
    if dist >= dist_to {
        return Touch::Apart(dist - dist_to);
    }
    for (i, g) in [(a, 1.0 - s), (b, s), (c, 1.0 - t), (d, t)] {
        p.touched[i] |= g > 0.0;
    }
    if dist < 1e-7 * dist_to {
        // Axes intersect: take the direction between the closest points of the substep's start.
        dv = sub(lerp(p.prev[a], p.prev[b], s), lerp(p.prev[c], p.prev[d], t));
        let l = norm(dv);
        if l < 1e-7 * dist_to {
            return Touch::Contact;
        }
        dist = 0.0;
        dv = dv.map(|x| x / l);
    } else {
        dv = dv.map(|x| x / dist);
    }
    let n = dv;
    p.ready(a);
    p.ready(c);
    let g = [1.0 - s, s, 1.0 - t, t];
    let idx = [a, b, c, d];
    let w = idx.map(|i| p.along(i, n));
    if w.iter().all(|&x| x <= 0.0) {
        return Touch::Contact;
    }
    let x = [p.across(a, b, n), p.across(c, d, n)];
    let depth = dist_to - dist;
    let lambda = depth / p.pair_compliance(g, w, x);
    p.apply(idx, g, w, x, lambda, n);
    if p.logging {
        p.log.push(Applied { idx, g, n });
    }
    // Friction on the relative tangential displacement over the substep.
    let pa1 = lerp(p.cur[a], p.cur[b], s);
    let pc1 = lerp(p.cur[c], p.cur[d], t);
    let pa0 = lerp(p.prev[a], p.prev[b], s);
    let pc0 = lerp(p.prev[c], p.prev[d], t);
    let rel = sub(sub(pa1, pa0), sub(pc1, pc0));
    let mu = (p.mu[a] * p.mu[c]).sqrt();
    if let Some((tl, tdir)) = tangential(rel, n) {
        let wt = idx.map(|i| p.along(i, tdir));
        let xt = [p.across(a, b, tdir), p.across(c, d, tdir)];
        let need = tl / p.pair_compliance(g, wt, xt);
        let avail = p.budget[id] + mu * lambda;
        let lt = need.min(avail);
        p.budget[id] = avail - lt;
        if lt > 0.0 {
            p.apply(idx, g, wt, xt, -lt, tdir);
        }
    }
    Touch::Contact
}

/// The length and direction of the part of `rel` normal to `n`; `None` when there is none.
#[inline]
fn tangential(rel: [f32; 3], n: [f32; 3]) -> Option<(f32, [f32; 3])> {
    let rn = dot(rel, n);
    let tan = [rel[0] - rn * n[0], rel[1] - rn * n[1], rel[2] - rn * n[2]];
    let tl = norm(tan);
    if !(tl > 0.0) {
        return None;
    }
    Some((tl, tan.map(|x| x / tl)))
}

/// A fixed surface a particle can touch.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Surface {
    /// The domain wall `x[axis] = 0` (`upper == false`) or `x[axis] = extent[axis]`.
    Wall { axis: usize, upper: bool },
    /// Obstacle number `k`.
    Obstacle(usize),
}

/// Project particle `i` out of `surface` (constraint `id`) (signed distance kept `≥ r + thickness`), with friction
/// coefficient `mu_surface` for the surface.
#[inline]
pub(crate) fn project_surface(
    p: &mut Particles,
    id: usize,
    i: usize,
    surface: Surface,
    extent: [f32; 3],
    obstacles: &[Obstacle],
    mu_surface: f32,
    thickness: f32,
) -> Touch {
    let x = p.cur[i];
    let (d, n) = match surface {
        Surface::Wall { axis, upper: false } => (x[axis], unit(axis, 1.0)),
        Surface::Wall { axis, upper: true } => (extent[axis] - x[axis], unit(axis, -1.0)),
        Surface::Obstacle(k) => {
            let d = obstacles[k].signed_distance(x);
            if d >= p.radius[i] + thickness {
                return Touch::Apart(d - (p.radius[i] + thickness));
            }
            (d, obstacles[k].normal(x))
        }
    };
    let r = p.radius[i];
    if d >= r + thickness {
        return Touch::Apart(d - (r + thickness));
    }
    p.touched[i] = true;
    let w = p.inv_mass[i];
    if w <= 0.0 {
        return Touch::Contact;
    }
    let depth = r + thickness - d;
    let lambda = depth / w;
    p.shift(i, depth, n);
    p.push(i, lambda, n);
    if p.logging {
        p.log.push(Applied {
            idx: [i; 4],
            g: [1.0, 0.0, 0.0, 0.0],
            n,
        });
    }
    let rel = sub(p.cur[i], p.prev[i]);
    let mu = (p.mu[i] * mu_surface).sqrt();
    if let Some((tl, tdir)) = tangential(rel, n) {
        let wt = w;
        if wt > 0.0 {
            let avail = p.budget[id] + mu * lambda;
            let lt = (tl / wt).min(avail);
            p.budget[id] = avail - lt;
            p.shift(i, -wt * lt, tdir);
            p.push(i, -lt, tdir);
        }
    }
    Touch::Contact
}

#[inline]
fn unit(axis: usize, s: f32) -> [f32; 3] {
    let mut n = [0.0; 3];
    n[axis] = s;
    n
}
