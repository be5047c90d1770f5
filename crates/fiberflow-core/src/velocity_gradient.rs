//! The velocity gradient `G_ab = ∂u_a/∂x_b` (1/s) at cell centres and the flow invariants read
//! off it: divergence `tr G`, vorticity `ω = ∇×u` and the Q-criterion `Q = ½(‖Ω‖² − ‖S‖²)`
//! (Hunt, Wray & Moin 1988), with `S = ½(G + Gᵀ)` the strain rate and `Ω = ½(G − Gᵀ)` the
//! rotation rate; `Q > 0` marks vortex cores, where rotation beats strain.
//!
//! The diagonal terms come straight from a cell's two faces, `(u_{i+½} − u_{i−½})/dx`, so the
//! divergence is exactly the one the pressure projection drives to zero. The cross terms are
//! central differences of the cell-centred velocity over the neighbouring cells (one-sided at a
//! wall, wrapped on a periodic axis): exact for a linear field, second order for a smooth one.

use crate::grid::{GridDims, MacVelocity};

/// `G[a][b] = ∂u_a/∂x_b` (1/s) per cell, in the grid's cell order `i + nx·(j + ny·k)`.
pub fn velocity_gradient(vel: &MacVelocity, periodic: [bool; 3]) -> Vec<[[f32; 3]; 3]> {
    let d = vel.dims;
    let centred = cell_centred(vel);
    let mut out = Vec::with_capacity(d.cells());
    for k in 0..d.n[2] {
        for j in 0..d.n[1] {
            for i in 0..d.n[0] {
                let idx = [i, j, k];
                let mut g = [[0.0f32; 3]; 3];
                for (a, row) in g.iter_mut().enumerate() {
                    for (b, gab) in row.iter_mut().enumerate() {
                        *gab = if a == b {
                            let lo = d.face(a, i, j, k);
                            let mut hi = idx;
                            hi[a] += 1;
                            (vel.c[a][d.face(a, hi[0], hi[1], hi[2])] - vel.c[a][lo]) / d.dx
                        } else {
                            cross_derivative(&centred[a], d, idx, b, periodic[b])
                        };
                    }
                }
                out.push(g);
            }
        }
    }
    out
}

/// `∂u_a/∂x_a` summed: the discrete divergence (1/s) per cell.
pub fn divergence(grad: &[[[f32; 3]; 3]]) -> Vec<f32> {
    grad.iter().map(|g| g[0][0] + g[1][1] + g[2][2]).collect()
}

/// `ω = (∂w/∂y − ∂v/∂z, ∂u/∂z − ∂w/∂x, ∂v/∂x − ∂u/∂y)` (1/s) per cell.
pub fn vorticity(grad: &[[[f32; 3]; 3]]) -> Vec<[f32; 3]> {
    grad.iter()
        .map(|g| [g[2][1] - g[1][2], g[0][2] - g[2][0], g[1][0] - g[0][1]])
        .collect()
}

/// `Q = ½(‖Ω‖² − ‖S‖²)` (1/s²) per cell, Frobenius norms.
pub fn q_criterion(grad: &[[[f32; 3]; 3]]) -> Vec<f32> {
    grad.iter()
        .map(|g| {
            let mut q = 0.0f32;
            for a in 0..3 {
                for b in 0..3 {
                    let (s, w) = (0.5 * (g[a][b] + g[b][a]), 0.5 * (g[a][b] - g[b][a]));
                    q += w * w - s * s;
                }
            }
            0.5 * q
        })
        .collect()
}

/// Each component averaged from its two faces to the cell centres, in cell order.
fn cell_centred(vel: &MacVelocity) -> [Vec<f32>; 3] {
    let d = vel.dims;
    std::array::from_fn(|a| {
        let mut out = Vec::with_capacity(d.cells());
        for k in 0..d.n[2] {
            for j in 0..d.n[1] {
                for i in 0..d.n[0] {
                    let mut hi = [i, j, k];
                    hi[a] += 1;
                    out.push(0.5 * (vel.c[a][d.face(a, i, j, k)] + vel.c[a][d.face(a, hi[0], hi[1], hi[2])]));
                }
            }
        }
        out
    })
}

/// `∂f/∂x_b` at cell `idx` of the cell-centred field `f`: central over the two neighbours,
/// one-sided where the axis ends at a wall, wrapped where it is periodic; 0 on a one-cell axis.
fn cross_derivative(f: &[f32], d: GridDims, idx: [usize; 3], b: usize, periodic: bool) -> f32 {
    let n = d.n[b];
    if n < 2 {
        return 0.0;
    }
    let at = |m: usize| {
        let mut c = idx;
        c[b] = m;
        f[d.cell(c[0], c[1], c[2])]
    };
    let m = idx[b];
    let (lo, hi) = if periodic {
        ((m + n - 1) % n, (m + 1) % n)
    } else {
        (m.saturating_sub(1), (m + 1).min(n - 1))
    };
    // Cells between the two samples: 2 for a central difference, 1 one-sided at a wall.
    let span = if periodic { 2.0 } else { (hi - lo) as f32 };
    (at(hi) - at(lo)) / (span * d.dx)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(n: usize, f: impl Fn([f32; 3]) -> [f32; 3] + Sync) -> MacVelocity {
        let mut v = MacVelocity::zeros(GridDims::new(n, n, n, 1.0 / n as f32));
        v.fill_with(|a, p| f(p)[a]);
        v
    }

    /// Solid-body rotation about z at rate Ω about the box centre: ω = (0, 0, 2Ω), Q = Ω², ∇·u = 0.
    #[test]
    fn solid_body_rotation_has_vorticity_two_omega_and_q_omega_squared() {
        let om = 3.0f32;
        let v = field(8, |p| [-om * (p[1] - 0.5), om * (p[0] - 0.5), 0.0]);
        let g = velocity_gradient(&v, [false; 3]);
        for w in vorticity(&g) {
            assert!(w[0].abs() < 1e-5 && w[1].abs() < 1e-5, "{w:?}");
            assert!((w[2] - 2.0 * om).abs() < 1e-4, "{w:?}");
        }
        for q in q_criterion(&g) {
            assert!((q - om * om).abs() < 1e-3, "Q = {q}");
        }
        assert!(divergence(&g).iter().all(|x| x.abs() < 1e-4));
    }

    /// A pure linear strain u = (a x, −a y, 0) has no vorticity and Q = −a² < 0.
    #[test]
    fn linear_strain_has_negative_q_and_no_vorticity() {
        let a = 2.0f32;
        let v = field(6, |p| [a * p[0], -a * p[1], 0.0]);
        let g = velocity_gradient(&v, [false; 3]);
        assert!(vorticity(&g).iter().flatten().all(|x| x.abs() < 1e-5));
        for q in q_criterion(&g) {
            assert!((q + a * a).abs() < 1e-3, "Q = {q}");
        }
    }

    /// A uniform expansion u = c·x has divergence 3c in every cell (face differences are exact).
    #[test]
    fn uniform_expansion_has_divergence_three_c() {
        let c = 1.5f32;
        let v = field(5, |p| [c * p[0], c * p[1], c * p[2]]);
        for x in divergence(&velocity_gradient(&v, [false; 3])) {
            assert!((x - 3.0 * c).abs() < 1e-4, "{x}");
        }
    }

    /// On a periodic box, u = (sin 2πy, 0, 0) has ω_z = −2π cos 2πy to second order in dx.
    #[test]
    fn periodic_shear_vorticity_matches_the_derivative_to_second_order() {
        let n = 32;
        let tau = std::f32::consts::TAU;
        let v = field(n, |p| [(tau * p[1]).sin(), 0.0, 0.0]);
        let w = vorticity(&velocity_gradient(&v, [true; 3]));
        let d = v.dims;
        let mut err = 0.0f32;
        for j in 0..n {
            let y = (j as f32 + 0.5) * d.dx;
            err = err.max((w[d.cell(0, j, 0)][2] + tau * (tau * y).cos()).abs());
        }
        // Central difference error ≈ (2π)³ dx²/6 ≈ 0.04 for n = 32.
        assert!(err < 0.05, "max error {err}");
    }
}
