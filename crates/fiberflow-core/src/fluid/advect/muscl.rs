//! Conservative (flux-form) finite-volume momentum advection on the MAC grid:
//! `∂u_a/∂t + ∇·(u u_a) = 0` on the control volume of each face of component `a`.
//!
//! Each face's control volume is the dual cell centred on it. Across its six sides flows the
//! momentum flux `F = V q`, `V` the advecting velocity normal to that side (on the sides normal
//! to `a`, at cell centres: the mean of the two `u_a` faces; on the others, at cell edges: the
//! mean of the two `u_b` faces that meet there) and `q` the advected component there,
//! reconstructed from each side by MUSCL with the monotonized-central limiter (van Leer 1977,
//! 1979): `q⁻ = q_m + ½σ_m`, `q⁺ = q_{m+1} − ½σ_{m+1}`,
//! `σ = minmod(2Δ⁻, ½(Δ⁻ + Δ⁺), 2Δ⁺)`. The flux is the Kurganov–Tadmor (2000, eq. 4.5) central
//! flux `F = ½V(q⁻ + q⁺) − ½|V|(q⁺ − q⁻)`, which for this linear flux is the upwind flux of the
//! limited reconstruction. Every side's flux enters the two volumes it separates with opposite
//! signs, computed once by the same expression, so in a periodic box the total momentum
//! `Σ_f u_f dx³` changes only by f32 round-off. Second order in space where the field is smooth,
//! first order at extrema (the limiter), no new extrema.
//!
//! The advecting velocity is the projected `uⁿ` (divergence-free, so a uniform field stays
//! uniform), frozen over the step; time integration is Heun's SSP-RK2 (Shu & Osher 1988), stable
//! for a Courant number `Σ_b max|u_b|·h/dx ≤ 1`: the step is split into the fewest equal
//! substeps `h` that keep it at most [`MAX_COURANT`]. Fixed faces keep their value; at walls the
//! stencil repeats the last lattice value and the wall's normal velocity (zero at a closed wall)
//! carries the flux through it; periodic axes wrap.

use crate::grid::{FaceMasks, GridDims, MacVelocity};
use rayon::prelude::*;

/// The largest Courant number `Σ_b max|u_b|·h/dx` of one substep.
pub const MAX_COURANT: f32 = 0.5;

/// Substeps of `dt` that keep the Courant number of `vel` at most [`MAX_COURANT`].
pub fn substeps(vel: &MacVelocity, dt: f32) -> usize {
    let peak: f32 = vel
        .c
        .iter()
        .map(|c| c.par_iter().map(|u| u.abs()).reduce(|| 0.0, f32::max))
        .sum();
    let c = (dt * peak / (vel.dims.dx * MAX_COURANT)).ceil();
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
    #[inline]
    fn at(&self, p: [isize; 3]) -> usize {
        let w = |b: usize| -> usize {
            if self.period[b] > 0 {
                p[b].rem_euclid(self.period[b] as isize) as usize
            } else {
                p[b].clamp(0, self.s[b] as isize - 1) as usize
            }
        };
        w(0) + self.s[0] * (w(1) + self.s[1] * w(2))
    }
}

/// The monotonized-central limited slope from the differences on either side.
#[inline]
fn limited_slope(dl: f32, dr: f32) -> f32 {
    if dl * dr <= 0.0 {
        return 0.0;
    }
    let m = (2.0 * dl.abs()).min(0.5 * (dl + dr).abs()).min(2.0 * dr.abs());
    m.copysign(dl)
}

/// The flux through the side between lattice points `m` and `m + 1` along `b` of the values
/// `q[m−1..=m+2]`, carried by `v`.
#[inline]
fn side_flux(q: [f32; 4], v: f32) -> f32 {
    let lo = q[1] + 0.5 * limited_slope(q[1] - q[0], q[2] - q[1]);
    let hi = q[2] - 0.5 * limited_slope(q[2] - q[1], q[3] - q[2]);
    0.5 * v * (lo + hi) - 0.5 * v.abs() * (hi - lo)
}

/// The momentum flux of component `a` through the side of the control volume at lattice point
/// `p` that faces `+b` (advecting field `w`, advected field `q`).
#[inline]
fn flux(w: &MacVelocity, q: &[f32], lat: &[Lattice; 3], a: usize, b: usize, p: [isize; 3]) -> f32 {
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
    side_flux(vals, v)
}

/// `out = q − (h/dx)·Σ_b (F₊ − F₋)`, or with `average` `out = ½(out + q − (h/dx)·Σ_b (F₊ − F₋))`
/// (each face reads only its own value of `out`), on every free face; fixed faces copy `q`.
fn stage(
    w: &MacVelocity,
    q: &MacVelocity,
    average: bool,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    lat: &[Lattice; 3],
    h: f32,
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
                    div += flux(w, qa, lat, a, b, p) - flux(w, qa, lat, a, b, m);
                }
                let next = qa[f] - k * div;
                *oi = if average { 0.5 * (*oi + next) } else { next };
            }
        });
    }
}

/// Advect `q` through the frozen field `w` over `dt` into `out` (substeps of Heun's method);
/// `stage_buf` is scratch. `out` may not alias `q`.
pub fn advect(
    w: &MacVelocity,
    q: &MacVelocity,
    out: &mut MacVelocity,
    stage_buf: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
) {
    let dims = w.dims;
    let lat: [Lattice; 3] = std::array::from_fn(|c| Lattice::new(&dims, c, periodic));
    let n = substeps(w, dt);
    let h = dt / n as f32;
    super::copy_into(out, q);
    for _ in 0..n {
        stage(w, out, false, stage_buf, masks, &lat, h);
        stage(w, stage_buf, true, out, masks, &lat, h);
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
            let (dims, masks, periodic) = periodic_box(n);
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
                advect(&w, &q, &mut out, &mut tmp, &masks, periodic, dt);
                std::mem::swap(&mut q, &mut out);
            }
            let s = dims.face_shape(1);
            let mut e = 0.0f64;
            for k in 0..s[2] {
                for j in 0..s[1] {
                    for i in 0..s[0] {
                        let x = dims.face_pos(1, i, j, k);
                        let exact = (std::f64::consts::TAU * (x[0] as f64 - 0.25)).sin();
                        e = e.max((q.c[1][dims.face(1, i, j, k)] as f64 - exact).abs());
                    }
                }
            }
            e
        };
        let (e16, e32) = (err(16), err(32));
        // The limiter clips the extrema (first order there), so the max-norm order is below
        // two; it must still be well above first order.
        let order = (e16 / e32).log2();
        assert!(
            e32 < 0.05 && order > 1.5,
            "16: {e16:.3e}, 32: {e32:.3e}, order {order:.2}"
        );
    }

    #[test]
    fn the_total_of_each_component_is_conserved_in_a_periodic_box() {
        let (dims, masks, periodic) = periodic_box(8);
        let mut w = MacVelocity::zeros(dims);
        w.fill_with(|a, x| (6.0 * x[(a + 1) % 3]).sin() + 0.3 * a as f32);
        let mut q = w.clone();
        q.fill_with(|a, x| (5.0 * x[(a + 2) % 3] + a as f32).cos() + 0.5);
        let (mut out, mut tmp) = (MacVelocity::zeros(dims), MacVelocity::zeros(dims));
        advect(&w, &q, &mut out, &mut tmp, &masks, periodic, 0.3);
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
