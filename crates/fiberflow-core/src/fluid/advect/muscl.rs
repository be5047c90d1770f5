//! Conservative (flux-form) finite-volume momentum advection on the MAC grid:
//! `∂u_a/∂t + ∇·(u u_a) = 0` on the control volume of each face of component `a`.
//!
//! Each face's control volume is the dual cell centred on it. Across its six sides flows the
//! momentum flux `F = V q`, `V` the advecting velocity normal to that side (on the sides normal
//! to `a`, at cell centres: the mean of the two `u_a` faces; on the others, at cell edges: the
//! mean of the two `u_b` faces that meet there) and `q` the advected component there,
//! reconstructed from each side by MUSCL (van Leer 1979): `q⁻ = q_m + ½σ_m`,
//! `q⁺ = q_{m+1} − ½σ_{m+1}`, with van Albada's smooth limited slope `σ` (`limited_slope`). The
//! flux is the Kurganov–Tadmor (2000, eq. 4.5) central flux `F = ½V(q⁻ + q⁺) − ½|V|(q⁺ − q⁻)`,
//! which for this linear flux is the upwind flux of the limited reconstruction. Every side's
//! flux enters the two volumes it separates with opposite signs, computed once by the same
//! expression, so in a periodic box the total momentum `Σ_f u_f dx³` changes only by f32
//! round-off. Second order in space where the field is smooth; near smooth extrema, where the
//! differences are comparable to the limiter's ε, the slope is flattened (first order in a few
//! cells, a region that shrinks with refinement); at steps of the data the slope is cut, and new
//! extrema stay below ε.
//!
//! The advecting velocity is the projected `uⁿ` (divergence-free, so a uniform field stays
//! uniform), frozen over the step; time integration is the third-order SSP Runge–Kutta method
//! (Shu & Osher 1988), whose strong-stability limit is that of forward Euler: the step is split
//! into the fewest equal substeps `h` that keep the Courant number `Σ_b max|u_b|·h/dx` at most
//! [`MAX_COURANT`]. Third order, so that the substeps' own error stays below the second-order
//! error of the step's splitting, and the step as a whole converges at second order in time
//! (with Heun's second-order method the substeps' error, about twice the splitting's on the
//! Beltrami flow, made the first halving of dt, which keeps the substep length, look
//! first order). Fixed faces keep their value; at walls the stencil repeats the last lattice
//! value and the wall's normal velocity (zero at a closed wall) carries the flux through it;
//! periodic axes wrap.

use crate::grid::{FaceMasks, GridDims, MacVelocity};
use rayon::prelude::*;

/// The largest Courant number `Σ_b max|u_b|·h/dx` of one substep.
pub const MAX_COURANT: f32 = 0.5;

/// `Σ_b max|u_b|` of `vel` (m/s).
fn peak_speed(vel: &MacVelocity) -> f32 {
    vel.c
        .iter()
        .map(|c| c.par_iter().map(|u| u.abs()).reduce(|| 0.0, f32::max))
        .sum()
}

/// Substeps of `dt` that keep the Courant number of `vel` at most [`MAX_COURANT`].
pub fn substeps(vel: &MacVelocity, dt: f32) -> usize {
    substeps_at(peak_speed(vel), vel.dims.dx, dt)
}

fn substeps_at(peak: f32, dx: f32, dt: f32) -> usize {
    let c = (dt * peak / (dx * MAX_COURANT)).ceil();
    if c.is_finite() {
        (c as usize).max(1)
    } else {
        1
    }
}

/// A component's lattice: its shape and, per axis, the period (0 when not periodic).
#[derive(Clone, Copy)]
struct Lattice {
    s: [usize; 3],
    period: [usize; 3],
}

impl Lattice {
    fn new(dims: &GridDims, c: usize, periodic: [bool; 3]) -> Self {
        Self {
            s: dims.face_shape(c),
            period: std::array::from_fn(|b| if periodic[b] { dims.n[b] } else { 0 }),
        }
    }
    /// Flat index of lattice point `p`, wrapped on periodic axes and clamped on the others.
    /// The stencils reach at most two points past an end, so one period added or taken away
    /// wraps them (a division only for anything further).
    #[inline]
    fn at(&self, p: [isize; 3]) -> usize {
        let w = |b: usize| -> usize {
            let x = p[b];
            if self.period[b] > 0 {
                let n = self.period[b] as isize;
                let y = if x < 0 {
                    x + n
                } else if x >= n {
                    x - n
                } else {
                    x
                };
                (if (0..n).contains(&y) { y } else { x.rem_euclid(n) }) as usize
            } else {
                x.clamp(0, self.s[b] as isize - 1) as usize
            }
        };
        w(0) + self.s[0] * (w(1) + self.s[1] * w(2))
    }
}

/// The limited slope from the differences `dl`, `dr` on either side: van Albada's smooth
/// average (van Albada, van Leer & Roberts 1982) `σ = (dl(dr² + ε²) + dr(dl² + ε²)) /
/// (dl² + dr² + 2ε²)`, set to zero where the differences have opposite signs and
/// `dl·dr < −ε²` (an extremum of the data at the scale of `ε`, where a slope would overshoot).
/// Away from that cut, σ is a smooth function of the data: the central slope where the field is
/// smooth, and, at a smooth extremum, where both differences are O(dx²) ≪ ε, the central slope
/// too. A limiter with a kink at every extremum (minmod, monotonized central) makes the
/// semi-discrete operator non-differentiable there, and the Runge–Kutta stages then lose their
/// order: the step becomes first order in time at a fixed grid. Overshoots are bounded by ε.
#[inline]
fn limited_slope(dl: f32, dr: f32, eps2: f32) -> f32 {
    if dl * dr < -eps2 {
        return 0.0;
    }
    let (l2, r2) = (dl * dl, dr * dr);
    let d = l2 + r2 + 2.0 * eps2;
    if d > 0.0 {
        (dl * (r2 + eps2) + dr * (l2 + eps2)) / d
    } else {
        0.0
    }
}

/// The limiter's ε² for an advecting field of `peak = Σ_b max|u_b|` on `dims`:
/// `ε = 2·peak·(dx/L)^{3/2}`, `L` the longest side of the domain (the scaling of
/// Venkatakrishnan 1995's `ε² = (K dx)³`, in units of the domain and the peak speed). It falls
/// faster than the differences of a smooth field, O(dx), so the limiter acts at its steps, and
/// slower than those at its smooth extrema, O(dx²), so it leaves those uncut once resolved.
/// The factor 2 is the smallest of those tried (1, 2) that keeps the flux form second order in
/// time on the Beltrami flow at 32³ (`tests/beltrami_time_order.rs`).
pub fn limiter_eps2(peak: f32, dims: &GridDims) -> f32 {
    let cells = dims.n.iter().copied().max().unwrap_or(1) as f32;
    let e = 2.0 * peak / (cells * cells.sqrt());
    e * e
}

/// The flux through the side between lattice points `m` and `m + 1` along `b` of the values
/// `q[m−1..=m+2]`, carried by `v`, with the limiter's `eps2`.
#[inline]
fn side_flux(q: [f32; 4], v: f32, eps2: f32) -> f32 {
    let lo = q[1] + 0.5 * limited_slope(q[1] - q[0], q[2] - q[1], eps2);
    let hi = q[2] - 0.5 * limited_slope(q[2] - q[1], q[3] - q[2], eps2);
    0.5 * v * (lo + hi) - 0.5 * v.abs() * (hi - lo)
}

/// The momentum flux of component `a` through the side of the control volume at lattice point
/// `p` that faces `+b` (advecting field `w`, advected field `q`, the limiter's `eps2`).
#[inline]
#[allow(clippy::too_many_arguments)]
fn flux(w: &MacVelocity, q: &[f32], lat: &[Lattice; 3], a: usize, b: usize, p: [isize; 3], eps2: f32) -> f32 {
    let la = &lat[a];
    let along = |d: isize| {
        let mut r = p;
        r[b] += d;
        q[la.at(r)]
    };
    let vals = [along(-1), along(0), along(1), along(2)];
    let v = if b == a {
        let mut r = p;
        r[a] += 1;
        0.5 * (w.c[a][la.at(p)] + w.c[a][la.at(r)])
    } else {
        // The two u_b faces at the edge: node p_b + 1 along b, cells p_a − 1 and p_a along a.
        let lb = &lat[b];
        let mut r = p;
        r[b] += 1;
        let hi = w.c[b][lb.at(r)];
        r[a] -= 1;
        0.5 * (w.c[b][lb.at(r)] + hi)
    };
    side_flux(vals, v, eps2)
}

/// One Euler stage blended with what `out` holds: `out = α·out + (1 − α)·(q − (h/dx)·Σ_b (F₊ − F₋))`,
/// computed as `out + (1 − α)·((q − out) − (h/dx)·Σ_b (F₊ − F₋))` (each face reads only its own
/// value of `out`; α = 0 overwrites it), on every free face; fixed faces copy `q`.
#[allow(clippy::too_many_arguments)]
fn stage(
    w: &MacVelocity,
    q: &MacVelocity,
    alpha: f32,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    lat: &[Lattice; 3],
    h: f32,
    eps2: f32,
) {
    let dims = w.dims;
    let k = h / dims.dx;
    for a in 0..3 {
        let s = dims.face_shape(a);
        let (qa, fixed) = (&q.c[a], &masks.fixed[a]);
        out.c[a].par_chunks_mut(s[0]).enumerate().for_each(|(row, o)| {
            let (j, kk) = ((row % s[1]) as isize, (row / s[1]) as isize);
            for (i, oi) in o.iter_mut().enumerate() {
                let f = row * s[0] + i;
                if fixed[f] != 0 {
                    *oi = qa[f];
                    continue;
                }
                let p = [i as isize, j, kk];
                let mut div = 0.0f32;
                for b in 0..3 {
                    let mut m = p;
                    m[b] -= 1;
                    div += flux(w, qa, lat, a, b, p, eps2) - flux(w, qa, lat, a, b, m, eps2);
                }
                let next = qa[f] - k * div;
                // The blend as an increment of `out`: a single rounding at the field's own
                // magnitude per stage (the difference `q − out` is exact for close values), so
                // the stages add no more round-off to the total momentum than Euler steps.
                *oi = if alpha == 0.0 {
                    next
                } else {
                    *oi + (1.0 - alpha) * ((qa[f] - *oi) - k * div)
                };
            }
        });
    }
}

/// Advect `q` through the frozen field `w` over `dt` into `out`, in substeps of the
/// third-order strong-stability-preserving Runge–Kutta method (Shu & Osher 1988, eq. 2.18):
/// `u₁ = u + hL(u)`, `u₂ = ¾u + ¼(u₁ + hL(u₁))`, `u + h = ⅓u + ⅔(u₂ + hL(u₂))`. `q` is consumed
/// as the third stage field and `stage_buf` is scratch; `out` may not alias either.
pub fn advect(
    w: &MacVelocity,
    q: &mut MacVelocity,
    out: &mut MacVelocity,
    stage_buf: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
) {
    let dims = w.dims;
    let lat: [Lattice; 3] = std::array::from_fn(|c| Lattice::new(&dims, c, periodic));
    let peak = peak_speed(w);
    let n = substeps_at(peak, dims.dx, dt);
    let (h, eps2) = (dt / n as f32, limiter_eps2(peak, &dims));
    super::copy_into(out, q);
    for _ in 0..n {
        stage(w, out, 0.0, stage_buf, masks, &lat, h, eps2);
        super::copy_into(q, out);
        stage(w, stage_buf, 0.75, q, masks, &lat, h, eps2);
        stage(w, q, 1.0 / 3.0, out, masks, &lat, h, eps2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Boundary;
    use crate::grid::{CellFlags, DomainBoundaries, Face};

    fn periodic_box(n: usize) -> (GridDims, FaceMasks, [bool; 3]) {
        let dims = GridDims::new(n, n, n, 1.0 / n as f32);
        let mut bc = DomainBoundaries::closed();
        for f in Face::ALL {
            bc.set(f, Boundary::Periodic);
        }
        (
            dims,
            FaceMasks::build(&CellFlags::all_fluid(dims), &bc),
            bc.periodic_axes(),
        )
    }

    #[test]
    fn a_uniform_translation_advects_a_smooth_profile_at_second_order() {
        // u = (1, 0, 0) carries w(x) = sin 2πx: after t = 0.25 it must read sin 2π(x − ¼).
        let err = |n: usize| {
            // A box of n × 4 × 4 cells: the profile varies along x only.
            let dims = GridDims::new(n, 4, 4, 1.0 / n as f32);
            let mut bc = DomainBoundaries::closed();
            for f in Face::ALL {
                bc.set(f, Boundary::Periodic);
            }
            let (masks, periodic) = (FaceMasks::build(&CellFlags::all_fluid(dims), &bc), bc.periodic_axes());
            let mut w = MacVelocity::zeros(dims);
            w.fill_with(|a, _| if a == 0 { 1.0 } else { 0.0 });
            let mut q = MacVelocity::zeros(dims);
            q.fill_with(|a, x| {
                if a == 1 {
                    (std::f32::consts::TAU * x[0]).sin()
                } else {
                    0.0
                }
            });
            let (mut out, mut tmp) = (MacVelocity::zeros(dims), MacVelocity::zeros(dims));
            let steps = n / 2;
            let dt = 0.25 / steps as f32;
            for _ in 0..steps {
                advect(&w, &mut q.clone(), &mut out, &mut tmp, &masks, periodic, dt);
                std::mem::swap(&mut q, &mut out);
            }
            let s = dims.face_shape(1);
            let (mut max, mut sq) = (0.0f64, 0.0f64);
            for k in 0..s[2] {
                for j in 0..s[1] {
                    for i in 0..s[0] {
                        let x = dims.face_pos(1, i, j, k);
                        let exact = (std::f64::consts::TAU * (x[0] as f64 - 0.25)).sin();
                        let e = (q.c[1][dims.face(1, i, j, k)] as f64 - exact).abs();
                        (max, sq) = (max.max(e), sq + e * e);
                    }
                }
            }
            (max, (sq / q.c[1].len() as f64).sqrt())
        };
        let (e32, e64) = (err(32), err(64));
        // Near the extrema, where the differences are comparable to the limiter's ε, the slope is
        // flattened (first order in a few cells there, a region that shrinks with refinement), so
        // the max-norm order lies below two; the rms order must be close to two.
        let (max_order, rms_order) = ((e32.0 / e64.0).log2(), (e32.1 / e64.1).log2());
        let figures = format!(
            "max 32 {:.3e}, 64 {:.3e}; rms 32 {:.3e}, 64 {:.3e}; orders {max_order:.2}, {rms_order:.2}",
            e32.0, e64.0, e32.1, e64.1
        );
        println!("sine advected: {figures}");
        assert!(e64.0 < 0.02 && max_order > 1.4 && rms_order > 1.8, "{figures}");
    }

    #[test]
    fn a_step_profile_overshoots_by_less_than_the_limiter_epsilon() {
        // u = (1, 0, 0) carries a top hat w = 1 on x ∈ [¼, ¾) once around the box at Courant ½.
        let n = 32;
        let (dims, masks, periodic) = periodic_box(n);
        let mut w = MacVelocity::zeros(dims);
        w.fill_with(|a, _| if a == 0 { 1.0 } else { 0.0 });
        let mut q = MacVelocity::zeros(dims);
        q.fill_with(|a, x| f32::from(a == 1 && (0.25..0.75).contains(&x[0])));
        let (mut out, mut tmp) = (MacVelocity::zeros(dims), MacVelocity::zeros(dims));
        for _ in 0..2 * n {
            advect(&w, &mut q, &mut out, &mut tmp, &masks, periodic, 0.5 / n as f32);
            std::mem::swap(&mut q, &mut out);
        }
        let eps = limiter_eps2(1.0, &dims).sqrt();
        let (lo, hi) = q.c[1].iter().fold((0.0f32, 0.0f32), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(lo > -eps && hi < 1.0 + eps, "range [{lo}, {hi}], ε = {eps}");
        // Still a top hat: the plateau is kept, not smeared out.
        assert!(hi > 0.99, "plateau {hi}");
    }

    #[test]
    fn the_total_of_each_component_is_conserved_in_a_periodic_box() {
        let (dims, masks, periodic) = periodic_box(8);
        let mut w = MacVelocity::zeros(dims);
        w.fill_with(|a, x| (6.0 * x[(a + 1) % 3]).sin() + 0.3 * a as f32);
        let mut q = w.clone();
        q.fill_with(|a, x| (5.0 * x[(a + 2) % 3] + a as f32).cos() + 0.5);
        let (mut out, mut tmp) = (MacVelocity::zeros(dims), MacVelocity::zeros(dims));
        advect(&w, &mut q.clone(), &mut out, &mut tmp, &masks, periodic, 0.3);
        for a in 0..3 {
            let s = dims.face_shape(a);
            // One copy of each periodic face: the last layer along `a` repeats the first.
            let sum = |f: &MacVelocity| -> f64 {
                let mut t = 0.0;
                for k in 0..s[2] {
                    for j in 0..s[1] {
                        for i in 0..s[0] {
                            let idx = [i, j, k];
                            if idx[a] < dims.n[a] {
                                t += f.c[a][dims.face(a, i, j, k)] as f64;
                            }
                        }
                    }
                }
                t
            };
            let (before, after) = (sum(&q), sum(&out));
            assert!(
                (before - after).abs() < 1e-5 * before.abs().max(1.0),
                "{a}: {before} → {after}"
            );
            assert!(out.c[a] != q.c[a], "the field moved");
        }
        assert!(substeps(&w, 0.3) > 1, "the step needs substeps at this Courant number");
    }
}
