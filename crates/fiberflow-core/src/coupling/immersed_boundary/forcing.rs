//! The forcing's linear algebra on the MAC faces: interpolate the fluid velocity at the
//! Lagrangian points with the Peskin 4-point kernel, spread corrections back with the same
//! weights, and solve for the corrections that remove the slip at all points at once.
//!
//! Each point `l` and component `a` carries a gain `g_l = Σ_m Σ_faces w_l w_m` over the open
//! (non-fixed) faces: how much of a unit correction spread by *all* points shows up at `l`.
//! `q_l = (V_l − U_l)/g_l` removes a uniform slip over a uniformly sampled boundary in one step,
//! whatever the point spacing and however much the kernels of neighbouring points overlap (the
//! Lagrangian "volume" of Uhlmann 2005 chosen point by point, as Pinelli et al. 2010 do with their
//! reproducing condition). The gains precondition conjugate gradients on `A q = V − U`,
//! `A_lm = Σ w_l w_m`, symmetric positive semi-definite (spreading is the transpose of
//! interpolation), one system per velocity component.
//!
//! Fixed faces (walls, obstacles, inflow) are read but never written: a wall's velocity is part
//! of what a point sees, and what a point's stencil puts on a wall is taken by the wall.
//!
//! Determinism: interpolation is parallel over points (read-only), spreading runs one velocity
//! component per task, each in point order, and the dot products are summed in point order, so
//! every result is the same for any thread count.

use crate::grid::peskin_delta::Peskin4Nodes;
use crate::grid::{FaceMasks, GridDims, MacVelocity};
use rayon::prelude::*;

/// `A p` for one component: `p_l` spread onto the open faces of `field` (all zero on entry, left
/// zero) and interpolated back at every point, `(A p)_l = Σ_m Σ_open w_l w_m p_m`.
pub(super) fn apply(
    nodes: &[Peskin4Nodes],
    dims: &GridDims,
    axis: usize,
    fixed: &[u8],
    field: &mut [f32],
    p: &[f32],
) -> Vec<f32> {
    for (n, &pl) in nodes.iter().zip(p) {
        if pl != 0.0 {
            n.for_each(dims, axis, |i, w| {
                if fixed[i] == 0 {
                    field[i] += pl * w;
                }
            });
        }
    }
    let field = &*field;
    let out = nodes.par_iter().map(|n| n.interpolate(dims, axis, field).0).collect();
    out
}

/// Clear the stencil faces of every point in `field`.
pub(super) fn clear(nodes: &[Peskin4Nodes], dims: &GridDims, axis: usize, field: &mut [f32]) {
    for n in nodes {
        n.for_each(dims, axis, |i, _| field[i] = 0.0);
    }
}

/// The points' kernel stencils on the faces, which faces are fixed, and the points' gains: what
/// every solve for the corrections reads.
pub struct Stencils<'a> {
    /// Each point's Peskin 4-point stencil.
    pub nodes: &'a [Peskin4Nodes],
    /// The grid.
    pub dims: &'a GridDims,
    /// Open and fixed faces.
    pub masks: &'a FaceMasks,
    /// Per point and component, the gain of [`gains`].
    pub gain: Vec<[f32; 3]>,
}

impl<'a> Stencils<'a> {
    /// The stencils of `nodes` with their gains, `load` the zeroed scratch fields (left zero).
    pub fn new(nodes: &'a [Peskin4Nodes], dims: &'a GridDims, masks: &'a FaceMasks, load: &mut [Vec<f32>; 3]) -> Self {
        let gain = gains(nodes, dims, masks, load);
        Self {
            nodes,
            dims,
            masks,
            gain,
        }
    }
}

/// Per point and component, the gain `g_l = (A·1)_l` of a unit correction spread by all points
/// (see the module doc), with `load` (per component, as many entries as faces, all zero) as
/// scratch, left zero again.
pub fn gains(nodes: &[Peskin4Nodes], dims: &GridDims, masks: &FaceMasks, load: &mut [Vec<f32>; 3]) -> Vec<[f32; 3]> {
    let ones = vec![1.0f32; nodes.len()];
    let per_axis: Vec<Vec<f32>> = load
        .par_iter_mut()
        .enumerate()
        .map(|(axis, field)| {
            let g = apply(nodes, dims, axis, &masks.fixed[axis], field, &ones);
            clear(nodes, dims, axis, field);
            g
        })
        .collect();
    (0..nodes.len())
        .map(|l| [per_axis[0][l], per_axis[1][l], per_axis[2][l]])
        .collect()
}

/// The corrections `q` (m/s, per point and component) that remove the slip `slip = V − U`:
/// `iterations` steps of conjugate gradients on `A q = slip`, preconditioned by the gains (its
/// first step is the gain-scaled direct forcing, `q = slip/g`, with the optimal step length),
/// from `start` (the last step's corrections at the same points) when it leaves a smaller
/// residual than zero does. Points with a zero gain (their whole stencil on fixed faces) get no
/// correction.
pub fn corrections(
    st: &Stencils,
    slip: &[[f32; 3]],
    start: Option<&[[f32; 3]]>,
    iterations: usize,
    load: &mut [Vec<f32>; 3],
) -> Vec<[f32; 3]> {
    let (nodes, dims, masks, gain) = (st.nodes, st.dims, st.masks, &st.gain);
    let per_axis: Vec<Vec<f32>> = load
        .par_iter_mut()
        .enumerate()
        .map(|(axis, field)| {
            let fixed = &masks.fixed[axis];
            let inv: Vec<f32> = gain
                .iter()
                .map(|g| if g[axis] > 1e-6 { 1.0 / g[axis] } else { 0.0 })
                .collect();
            let dot = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum::<f64>();
            let mut r: Vec<f32> = slip
                .iter()
                .zip(&inv)
                .map(|(s, i)| if *i > 0.0 { s[axis] } else { 0.0 })
                .collect();
            let mut q = vec![0.0f32; nodes.len()];
            if let Some(q0) = start {
                let q0: Vec<f32> = q0
                    .iter()
                    .zip(&inv)
                    .map(|(q, i)| if *i > 0.0 { q[axis] } else { 0.0 })
                    .collect();
                let a0 = apply(nodes, dims, axis, fixed, field, &q0);
                clear(nodes, dims, axis, field);
                let r0: Vec<f32> = r.iter().zip(&a0).map(|(r, a)| r - a).collect();
                let norm = |v: &[f32]| {
                    v.iter()
                        .zip(&inv)
                        .map(|(x, i)| (*x as f64).powi(2) * *i as f64)
                        .sum::<f64>()
                };
                if norm(&r0) < norm(&r) {
                    (q, r) = (q0, r0);
                }
            }
            let mut z: Vec<f32> = r.iter().zip(&inv).map(|(r, i)| r * i).collect();
            let mut d = z.clone();
            let mut rz = dot(&r, &z);
            for _ in 0..iterations {
                if rz <= 0.0 {
                    break;
                }
                let ad = apply(nodes, dims, axis, fixed, field, &d);
                clear(nodes, dims, axis, field);
                let dad = dot(&d, &ad);
                if dad <= 0.0 {
                    break;
                }
                let alpha = (rz / dad) as f32;
                for l in 0..q.len() {
                    q[l] += alpha * d[l];
                    r[l] -= alpha * ad[l];
                    z[l] = r[l] * inv[l];
                }
                let rz_new = dot(&r, &z);
                let beta = (rz_new / rz) as f32;
                rz = rz_new;
                for l in 0..d.len() {
                    d[l] = z[l] + beta * d[l];
                }
            }
            q
        })
        .collect();
    (0..nodes.len())
        .map(|l| [per_axis[0][l], per_axis[1][l], per_axis[2][l]])
        .collect()
}

/// The fluid velocity (m/s) at every point.
pub fn interpolate_all(vel: &MacVelocity, nodes: &[Peskin4Nodes]) -> Vec<[f32; 3]> {
    let dims = vel.dims;
    nodes
        .par_iter()
        .map(|n| std::array::from_fn(|axis| n.interpolate(&dims, axis, &vel.c[axis]).0))
        .collect()
}

/// What one spreading put where (m/s summed over faces): per point and component the total
/// (open and fixed faces), and per component the sums over open and over fixed faces.
pub struct Spread {
    /// Per point and component, the total over open and fixed faces.
    pub per_point: Vec<[f64; 3]>,
    /// Per component, the sum over open faces.
    pub open: [f64; 3],
    /// Per component, the sum over fixed faces.
    pub fixed: [f64; 3],
}

/// Add `q_l·w` to every open face of each point's stencil, component by component in point
/// order; every increment is summed in f64 exactly as it was computed.
pub fn spread_all(vel: &mut MacVelocity, masks: &FaceMasks, nodes: &[Peskin4Nodes], q: &[[f32; 3]]) -> Spread {
    let dims = vel.dims;
    let sums: Vec<(Vec<f64>, f64, f64)> = vel
        .c
        .par_iter_mut()
        .enumerate()
        .map(|(axis, field)| {
            let fixed = &masks.fixed[axis];
            let (mut free, mut walls) = (0.0f64, 0.0f64);
            let mut per_point = vec![0.0f64; nodes.len()];
            for ((n, ql), total) in nodes.iter().zip(q).zip(per_point.iter_mut()) {
                let value = ql[axis];
                if value == 0.0 {
                    continue;
                }
                let (mut f, mut w) = (0.0f64, 0.0f64);
                n.for_each(&dims, axis, |i, wt| {
                    let add = value * wt;
                    if fixed[i] == 0 {
                        field[i] += add;
                        f += add as f64;
                    } else {
                        w += add as f64;
                    }
                });
                (free, walls, *total) = (free + f, walls + w, f + w);
            }
            (per_point, free, walls)
        })
        .collect();
    Spread {
        per_point: (0..nodes.len())
            .map(|l| [sums[0].0[l], sums[1].0[l], sums[2].0[l]])
            .collect(),
        open: [sums[0].1, sums[1].1, sums[2].1],
        fixed: [sums[0].2, sums[1].2, sums[2].2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{CellFlags, DomainBoundaries};

    /// Spreading is the transpose of interpolation on the open faces: `⟨S q, u⟩ = ⟨q, I u⟩`.
    #[test]
    fn spreading_is_the_adjoint_of_interpolation() {
        let dims = GridDims::new(10, 9, 8, 0.1);
        let bc = DomainBoundaries::closed();
        let masks = FaceMasks::build(&CellFlags::all_fluid(dims), &bc);
        let pts = [[0.31f32, 0.42, 0.27], [0.05, 0.5, 0.6], [0.77, 0.12, 0.4]];
        let nodes: Vec<Peskin4Nodes> = pts.iter().map(|p| Peskin4Nodes::new(&dims, *p, [false; 3])).collect();
        let mut u = MacVelocity::zeros(dims);
        for (axis, c) in u.c.iter_mut().enumerate() {
            for (i, v) in c.iter_mut().enumerate() {
                // Zero on fixed faces, as the boundary stage leaves a closed box at rest.
                *v = if masks.fixed[axis][i] == 0 {
                    ((i * 31 + axis * 7) % 17) as f32 * 0.1 - 0.8
                } else {
                    0.0
                };
            }
        }
        let q = [[0.3f32, -0.2, 0.5], [1.0, 0.4, -0.7], [-0.6, 0.9, 0.2]];
        let iu = interpolate_all(&u, &nodes);
        let mut s = MacVelocity::zeros(dims);
        spread_all(&mut s, &masks, &nodes, &q);
        let lhs: f64 = (0..3)
            .map(|a| {
                s.c[a]
                    .iter()
                    .zip(&u.c[a])
                    .map(|(x, y)| (*x as f64) * (*y as f64))
                    .sum::<f64>()
            })
            .sum();
        let rhs: f64 = q
            .iter()
            .zip(&iu)
            .map(|(a, b)| (0..3).map(|k| (a[k] * b[k]) as f64).sum::<f64>())
            .sum();
        assert!((lhs - rhs).abs() < 1e-5 * rhs.abs().max(1.0), "{lhs} vs {rhs}");
    }

    /// A uniform slip along a straight line of points spaced one cell apart is removed by one
    /// correction to 1e-3 in the interior (the gains account for the overlapping kernels).
    #[test]
    fn one_correction_removes_a_uniform_slip_along_a_line() {
        let dims = GridDims::new(16, 24, 16, 1.0 / 16.0);
        let masks = FaceMasks::build(&CellFlags::all_fluid(dims), &DomainBoundaries::closed());
        let nodes: Vec<Peskin4Nodes> = (0..=16)
            .map(|k| Peskin4Nodes::new(&dims, [0.52, 0.23 + k as f32 / 16.0, 0.47], [false; 3]))
            .collect();
        let mut load: [Vec<f32>; 3] = std::array::from_fn(|a| vec![0.0; dims.faces(a)]);
        let g = gains(&nodes, &dims, &masks, &mut load);
        assert!(load.iter().all(|c| c.iter().all(|v| *v == 0.0)), "scratch left zero");
        let mut u = MacVelocity::zeros(dims);
        let q: Vec<[f32; 3]> = g.iter().map(|g| [1.0 / g[0], 1.0 / g[1], 1.0 / g[2]]).collect();
        spread_all(&mut u, &masks, &nodes, &q);
        let after = interpolate_all(&u, &nodes);
        for (l, v) in after.iter().enumerate().skip(4).take(9) {
            for a in 0..3 {
                assert!((v[a] - 1.0).abs() < 1e-3, "point {l} component {a}: {}", v[a]);
            }
        }
    }
}
