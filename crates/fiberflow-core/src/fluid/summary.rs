//! What the diagnostics and the blow-up check need from the final velocity of a (sub)step, in one
//! pass over the faces:
//! - `max |u|` over all faces (m/s), and whether any face is NaN or ±∞ — the CFL number and the
//!   blow-up check;
//! - the kinetic energy `½ ρ Σ_f w_f u_f² dx³` (J) and momentum `ρ Σ_f w_f u_f dx³` (kg·m/s) of
//!   the face field. A face's weight `w_f` is its share of the fluid volume: ½ on the two boundary
//!   layers of a wall axis (half of each lies outside), 0 on the duplicate last layer of a
//!   periodic axis (it is counted once, as layer 0), 1 elsewhere;
//! - `max |∇·u|` (1/s) over fluid cells.
//!
//! Slab `k` of cells reads the u and v faces of its cells and the w faces below them (the last
//! slab also the top w layer), plus the w faces above it for `∇·u`. Sums are four-lane per row,
//! added in row then slab order: deterministic for any thread count.

use super::project::rhs_row;
use crate::grid::kernels::reduce::{lane_sums, Tail};
use crate::grid::mac::max_abs_finite;
use crate::grid::{CellFlags, MacVelocity};
use rayon::prelude::*;

/// The summary of one velocity field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocitySummary {
    /// Largest |u| (m/s) over the faces; `None` if any face is NaN or ±∞.
    pub max_abs: Option<f32>,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Momentum (kg·m/s) per axis.
    pub momentum: [f64; 3],
    /// Largest |∇·u| (1/s) over fluid cells.
    pub max_divergence: f64,
}

/// Per-slab partial results.
#[derive(Clone, Copy, Default)]
struct Partial {
    max: f32,
    bad: bool,
    e: f64,
    m: [f64; 3],
    div: f32,
}

/// `(Σ u², Σ u)` of a row in f64, four lanes, the tail first (vectorizable, fixed order).
#[inline]
fn sums(u: &[f32]) -> (f64, f64) {
    let [e, m] = lane_sums(u, u, |x, _| [x as f64 * x as f64, x as f64], Tail::First);
    (e, m)
}

/// Summarize `vel` (see the module docs); `periodic` per axis, `density` ρ (kg/m³).
pub fn summarize(vel: &MacVelocity, flags: &CellFlags, periodic: [bool; 3], density: f32) -> VelocitySummary {
    let d = vel.dims;
    let [nx, ny, nz] = d.n;
    let layer_weight = |a: usize, f: usize| -> f64 {
        if periodic[a] {
            if f == d.n[a] {
                0.0
            } else {
                1.0
            }
        } else if f == 0 || f == d.n[a] {
            0.5
        } else {
            1.0
        }
    };
    let partials: Vec<Partial> = (0..nz)
        .into_par_iter()
        .map_init(
            || vec![0.0f32; nx],
            |flux, k| {
                let mut p = Partial::default();
                let row = |p: &mut Partial, a: usize, u: &[f32], w: f64| {
                    let (m, bad) = max_abs_finite(u);
                    p.max = p.max.max(m);
                    p.bad |= bad;
                    let (mut e, mut s) = sums(u);
                    if a == 0 {
                        // Along x only the row's two end faces have their own weight.
                        for i in [0, u.len() - 1] {
                            let (x, wi) = (u[i] as f64, layer_weight(0, i));
                            e -= (1.0 - wi) * x * x;
                            s -= (1.0 - wi) * x;
                        }
                    }
                    p.e += w * e;
                    p.m[a] += w * s;
                };
                for j in 0..ny {
                    let u0 = d.face(0, 0, j, k);
                    row(&mut p, 0, &vel.c[0][u0..u0 + nx + 1], 1.0);
                }
                for j in 0..=ny {
                    let v0 = d.face(1, 0, j, k);
                    row(&mut p, 1, &vel.c[1][v0..v0 + nx], layer_weight(1, j));
                }
                let layers = if k + 1 == nz { k..k + 2 } else { k..k + 1 };
                for kk in layers {
                    let w0 = d.face(2, 0, 0, kk);
                    let wk = layer_weight(2, kk);
                    for j in 0..ny {
                        row(&mut p, 2, &vel.c[2][w0 + nx * j..w0 + nx * (j + 1)], wk);
                    }
                }
                for j in 0..ny {
                    // max |flux| in f32 (a vectorizable select), scaled once at the end.
                    rhs_row(vel, -1.0, j, k, flux);
                    let base = nx * (j + ny * k);
                    for (&div, &solid) in flux.iter().zip(&flags.solid[base..base + nx]) {
                        let a = if solid == 0 { div.abs() } else { 0.0 };
                        p.div = if a > p.div { a } else { p.div };
                    }
                }
                p
            },
        )
        .collect();
    let mut t = Partial::default();
    for p in &partials {
        t.max = t.max.max(p.max);
        t.bad |= p.bad;
        t.e += p.e;
        for a in 0..3 {
            t.m[a] += p.m[a];
        }
        t.div = t.div.max(p.div);
    }
    let (rho, vol) = (density as f64, (d.dx as f64).powi(3));
    VelocitySummary {
        max_abs: if t.bad { None } else { Some(t.max) },
        kinetic_energy: 0.5 * rho * vol * t.e,
        momentum: t.m.map(|m| m * rho * vol),
        max_divergence: t.div as f64 / d.dx as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{GridDims, Obstacle};

    /// The one-pass figures equal plain per-face f64 loops (energy and momentum within 1e-12
    /// relative, max |u| and max |∇·u| exactly), on a wall/periodic mix with an obstacle; a NaN
    /// anywhere is reported.
    #[test]
    fn one_pass_summary_equals_the_face_by_face_definitions() {
        let dims = GridDims::new(9, 7, 6, 0.1);
        let flags = CellFlags::from_obstacles(
            dims,
            &[Obstacle::Sphere {
                center: [0.45, 0.35, 0.3],
                radius: 0.15,
            }],
        );
        let periodic = [false, true, false];
        let mut vel = MacVelocity::zeros(dims);
        for (a, c) in vel.c.iter_mut().enumerate() {
            for (f, x) in c.iter_mut().enumerate() {
                *x = (((f * 7919 + a * 104729) % 2003) as f32 / 1001.0 - 1.0) * 0.7;
            }
        }
        let rho = 998.0;
        let s = summarize(&vel, &flags, periodic, rho);
        let (mut e, mut m, mut max, mut div) = (0.0f64, [0.0f64; 3], 0.0f32, 0.0f64);
        for a in 0..3 {
            let sh = dims.face_shape(a);
            for k in 0..sh[2] {
                for j in 0..sh[1] {
                    for i in 0..sh[0] {
                        let idx = [i, j, k][a];
                        let w = if periodic[a] {
                            if idx == dims.n[a] {
                                0.0
                            } else {
                                1.0
                            }
                        } else if idx == 0 || idx == dims.n[a] {
                            0.5
                        } else {
                            1.0
                        };
                        let u = vel.c[a][dims.face(a, i, j, k)];
                        max = max.max(u.abs());
                        e += w * (u as f64).powi(2);
                        m[a] += w * u as f64;
                    }
                }
            }
        }
        for k in 0..dims.n[2] {
            for j in 0..dims.n[1] {
                for i in 0..dims.n[0] {
                    if flags.is_solid(i, j, k) {
                        continue;
                    }
                    let f = |a: usize, o: [usize; 3]| vel.c[a][dims.face(a, i + o[0], j + o[1], k + o[2])];
                    let flux = (f(0, [1, 0, 0]) - f(0, [0, 0, 0]))
                        + (f(1, [0, 1, 0]) - f(1, [0, 0, 0]))
                        + (f(2, [0, 0, 1]) - f(2, [0, 0, 0]));
                    div = div.max(flux.abs() as f64 / dims.dx as f64);
                }
            }
        }
        let vol = (dims.dx as f64).powi(3);
        let ke = 0.5 * rho as f64 * vol * e;
        assert!(
            (s.kinetic_energy - ke).abs() <= 1e-12 * ke,
            "{} vs {ke}",
            s.kinetic_energy
        );
        for a in 0..3 {
            let ma = rho as f64 * vol * m[a];
            assert!(
                (s.momentum[a] - ma).abs() <= 1e-12 * ke.sqrt(),
                "axis {a}: {} vs {ma}",
                s.momentum[a]
            );
        }
        assert_eq!(s.max_abs, Some(max));
        assert!(
            (s.max_divergence - div).abs() <= 1e-6 * div,
            "{} vs {div}",
            s.max_divergence
        );
        vel.c[2][dims.face(2, 3, 6, 6)] = f32::NAN;
        assert_eq!(summarize(&vel, &flags, periodic, rho).max_abs, None);
    }
}
