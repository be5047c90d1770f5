//! Pressure projection: make the velocity divergence-free.
//!
//! Solves the pressure Poisson equation `∇²p = (ρ/dt)·∇·u*` on fluid cells with Neumann
//! conditions on fixed faces (walls, inflow, obstacles), Dirichlet `p = 0` on outflow faces and
//! wrap-around on periodic axes, then subtracts `(dt/ρ)·∇p` from every non-fixed face.
//! Pressure is in Pa. Solvers ([`PressureSolver`]): multigrid-preconditioned CG (default), CG with
//! a simple preconditioner, and the original system's Gauss–Seidel/SOR relaxation.

mod mgpcg;
mod pcg;
mod poisson;
mod relaxation;

use crate::error::{invalid, SimResult};
use crate::fluid::boundary::sync_periodic;
use crate::grid::{CellFlags, DomainBoundaries, FaceMasks, GridDims, MacVelocity};
use mgpcg::Hierarchy;
use pcg::CgVectors;
use poisson::{dot, jacobi, Level, NullSpace, FLUID};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which linear solver the projection uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum PressureSolver {
    /// Conjugate gradient preconditioned by a geometric multigrid V-cycle (McAdams et al. 2010).
    #[default]
    Mgpcg,
    /// Conjugate gradient with a Jacobi/incomplete-Cholesky preconditioner.
    Pcg,
    /// Gauss–Seidel / SOR iterated to the tolerance (Foster & Metaxas 1996).
    Relaxation,
}

/// Projection parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PressureParams {
    /// Linear solver. Default `Mgpcg`.
    pub solver: PressureSolver,
    /// Stop when ‖r‖₂/‖b‖₂ falls below this. Default 1e-5.
    pub tolerance: f64,
    /// Iteration cap. Default 500 (relaxation: multiplied by 20).
    pub max_iterations: usize,
    /// SOR over-relaxation factor for `Relaxation`, in (0, 2). Default 1.7.
    pub sor_omega: f32,
}

impl Default for PressureParams {
    fn default() -> Self {
        Self {
            solver: PressureSolver::Mgpcg,
            tolerance: 1e-5,
            max_iterations: 500,
            sor_omega: 1.7,
        }
    }
}

/// What one solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    pub iterations: usize,
    /// Final relative residual ‖r‖₂/‖b‖₂.
    pub residual: f64,
    /// Whether the tolerance was reached within the cap.
    pub converged: bool,
}

/// Solver scratch (never serialized): the fine level's cell bytes, the CG vectors, the multigrid
/// hierarchy and the null-space description. Rebuilt, never saved.
#[derive(Debug)]
pub struct PressureWorkspace {
    dims: GridDims,
    fine: Level,
    mg: Hierarchy,
    null: NullSpace,
    /// The pressure iterate in f64: f32 storage would put a floor of ~ε·N²/π² under the
    /// relative residual of smooth pressures (hydrostatic-like fields at 128³: ~1e-4).
    x: Vec<f64>,
    r: Vec<f32>,
    d: Vec<f32>,
    q: Vec<f32>,
    z: Vec<f32>,
}

impl Default for PressureWorkspace {
    fn default() -> Self {
        let dims = GridDims::new(1, 1, 1, 1.0);
        let flags = CellFlags::all_fluid(dims);
        let bc = DomainBoundaries::closed();
        let masks = FaceMasks::build(&flags, &bc);
        Self::new(&flags, &masks, &bc)
    }
}

impl PressureWorkspace {
    /// Build the workspace for a grid, its obstacles and boundaries.
    pub fn new(flags: &CellFlags, masks: &FaceMasks, bc: &DomainBoundaries) -> Self {
        let dims = flags.dims;
        let fine = Level::fine(flags, masks, bc);
        let null = NullSpace::find(&fine);
        let mg = Hierarchy::new(&fine);
        let n = dims.cells();
        Self {
            dims,
            fine,
            mg,
            null,
            x: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            q: vec![0.0; n],
            z: vec![0.0; n],
        }
    }
    /// Bytes of heap memory held.
    pub fn bytes(&self) -> usize {
        let v = [&self.r, &self.d, &self.q, &self.z];
        self.fine.bytes()
            + self.mg.bytes()
            + self.null.bytes()
            + 8 * self.x.capacity()
            + v.iter().map(|v| 4 * v.capacity()).sum::<usize>()
    }
}

/// Project `vel` onto divergence-free fields. `pressure` (Pa, one value per cell) is the warm
/// start on entry and the solution on exit. Fixed faces are never modified.
#[allow(clippy::too_many_arguments)]
pub fn project(
    vel: &mut MacVelocity,
    pressure: &mut [f32],
    flags: &CellFlags,
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    density: f32,
    dt: f32,
    params: &PressureParams,
    ws: &mut PressureWorkspace,
) -> SimResult<SolveStats> {
    let dims = flags.dims;
    if vel.dims.n != dims.n {
        return invalid(format!(
            "pressure projection: velocity grid {:?} differs from the cell grid {:?}",
            vel.dims.n, dims.n
        ));
    }
    if pressure.len() != dims.cells() {
        return invalid(format!(
            "pressure projection: pressure has {} values, the grid has {} cells",
            pressure.len(),
            dims.cells()
        ));
    }
    if !(density > 0.0 && density.is_finite()) {
        return invalid(format!("pressure projection: density must be > 0 (got {density})"));
    }
    if !(dt > 0.0 && dt.is_finite()) {
        return invalid(format!("pressure projection: dt must be > 0 (got {dt})"));
    }
    if params.tolerance.is_nan() || params.tolerance <= 0.0 {
        return invalid(format!(
            "pressure projection: tolerance must be > 0 (got {})",
            params.tolerance
        ));
    }
    if params.solver == PressureSolver::Relaxation && !(params.sor_omega > 0.0 && params.sor_omega < 2.0) {
        return invalid(format!(
            "pressure projection: sor_omega must be in (0, 2) (got {})",
            params.sor_omega
        ));
    }
    if ws.dims.n != dims.n {
        *ws = PressureWorkspace::new(flags, masks, bc);
    }
    let dx = dims.dx;
    // A p = −(ρ dx/dt) Σ_faces u*·n  (see poisson.rs); the gradient update uses k = dt/(ρ dx).
    let scale = (density as f64 * dx as f64 / dt as f64) as f32;
    let PressureWorkspace {
        fine,
        mg,
        null,
        x,
        r,
        d,
        q,
        z,
        ..
    } = ws;
    let (fine, null) = (&*fine, &*null);
    divergence_rhs(vel, fine, scale, r);
    let means = null.means(fine, r);
    null.remove_mean(fine, r);
    let bnorm = dot(r, r).sqrt();
    if bnorm == 0.0 {
        // Already divergence-free: the pressure is zero (up to a constant on closed domains).
        pressure.par_iter_mut().for_each(|p| *p = 0.0);
        return Ok(SolveStats {
            iterations: 0,
            residual: 0.0,
            converged: true,
        });
    }
    if !bnorm.is_finite() {
        // Non-finite velocity: leave it for the caller's finiteness check, which names the step.
        return Ok(SolveStats {
            iterations: 0,
            residual: f64::NAN,
            converged: false,
        });
    }
    x.par_iter_mut()
        .zip(pressure.par_iter())
        .for_each(|(x, &p)| *x = p as f64);
    null.remove_mean(fine, x);
    // Round-off floor: f32 velocities carry flux errors of ~1e-7·max|u| per cell, so a residual
    // below `FLOOR·scale·max|u|·√N` (an RMS divergence of FLOOR·max|u|/dx) is unreachable and
    // chasing it only amplifies round-off. The relative tolerance applies above that floor.
    const FLOOR: f64 = 1e-6;
    let floor = FLOOR * scale as f64 * vel.max_abs() as f64 * (fine.cells() as f64).sqrt();
    if bnorm <= floor {
        return Ok(SolveStats {
            iterations: 0,
            residual: bnorm / floor * FLOOR,
            converged: true,
        });
    }
    let tol = params.tolerance.max(floor / bnorm);
    let cap = params.max_iterations.max(1);
    let stats = {
        let vel = &*vel;
        let true_residual = |x: &[f64], out: &mut [f32]| residual_from_velocity(vel, fine, scale, null, &means, x, out);
        // A warm start worse than zero (e.g. the pressure of an impulsive projection at a much
        // smaller dt) is dropped: starting from it would only cost accuracy and iterations.
        if true_residual(x, r) > bnorm * bnorm {
            x.par_iter_mut().for_each(|v| *v = 0.0);
        }
        match params.solver {
            PressureSolver::Pcg => {
                let v = CgVectors { r, d, q, z };
                pcg::solve(fine, null, x, v, true_residual, bnorm, tol, cap, |r, z, _| {
                    jacobi(fine, r, z);
                })
            }
            PressureSolver::Mgpcg => {
                let v = CgVectors { r, d, q, z };
                pcg::solve(fine, null, x, v, true_residual, bnorm, tol, cap, |r, z, s| {
                    mg.precondition(fine, r, z, s);
                })
            }
            PressureSolver::Relaxation => relaxation::solve(
                fine,
                null,
                x,
                r,
                d,
                q,
                true_residual,
                bnorm,
                tol,
                cap * 20,
                params.sor_omega,
            ),
        }
    };
    null.remove_mean(fine, x);
    apply_gradient(vel, x, masks, bc, dt as f64 / (density as f64 * dx as f64));
    sync_periodic(vel, bc);
    pressure
        .par_iter_mut()
        .zip(x.par_iter())
        .for_each(|(p, &x)| *p = x as f32);
    Ok(stats)
}

/// `−scale · Σ_faces u·n` of cell `(i, j, k)` (`n` outward): the right-hand side `b_c`.
#[inline]
fn rhs_cell(vel: &MacVelocity, scale: f32, i: usize, j: usize, k: usize) -> f32 {
    let d = vel.dims;
    let (u, v, w) = (&vel.c[0], &vel.c[1], &vel.c[2]);
    let flux = (u[d.face(0, i + 1, j, k)] - u[d.face(0, i, j, k)])
        + (v[d.face(1, i, j + 1, k)] - v[d.face(1, i, j, k)])
        + (w[d.face(2, i, j, k + 1)] - w[d.face(2, i, j, k)]);
    -scale * flux
}

/// `out = b − A x` with `b` from the velocity (projected onto the range of `A` by `means`) and
/// `A x` in f64; returns `‖out‖²` (deterministic: per-slab partial sums).
fn residual_from_velocity(
    vel: &MacVelocity,
    level: &Level,
    scale: f32,
    null: &NullSpace,
    means: &[f64],
    x: &[f64],
    out: &mut [f32],
) -> f64 {
    let [nx, ny, _] = vel.dims.n;
    let partial: Vec<f64> = out
        .par_chunks_mut(nx * ny)
        .enumerate()
        .map(|(k, o)| {
            let mut s = 0.0f64;
            for j in 0..ny {
                for i in 0..nx {
                    let c = i + nx * (j + ny * k);
                    let r = if level.mask[c] & FLUID != 0 {
                        let b = rhs_cell(vel, scale, i, j, k) as f64 - null.offset(means, level, c);
                        (b - level.ax64(x, i, j, k)) as f32
                    } else {
                        0.0
                    };
                    o[i + nx * j] = r;
                    s += r as f64 * r as f64;
                }
            }
            s
        })
        .collect();
    partial.iter().sum()
}

/// `b_c = −scale · Σ_faces u·n` over fluid cells (`n` outward), 0 in solid cells.
fn divergence_rhs(vel: &MacVelocity, level: &Level, scale: f32, b: &mut [f32]) {
    let [nx, ny, _] = vel.dims.n;
    b.par_chunks_mut(nx * ny).enumerate().for_each(|(k, out)| {
        for j in 0..ny {
            for i in 0..nx {
                let c = i + nx * (j + ny * k);
                out[i + nx * j] = if level.mask[c] & FLUID != 0 {
                    rhs_cell(vel, scale, i, j, k)
                } else {
                    0.0
                };
            }
        }
    });
}

/// `u −= k·(p_hi − p_lo)` on every non-fixed face (`k = dt/(ρ dx)`); ghosts outside an open face
/// hold 0 Pa, periodic axes wrap.
/// `u −= k·(p_hi − p_lo)` on every non-fixed face (`k = dt/(ρ·dx)` for a pressure in Pa); outside an
/// open face the pressure is 0, periodic axes wrap.
pub(crate) fn apply_gradient<T: Copy + Into<f64> + Sync>(
    vel: &mut MacVelocity,
    p: &[T],
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    k: f64,
) {
    let d = vel.dims;
    let n = d.n;
    let periodic = bc.periodic_axes();
    for axis in 0..3 {
        let s = d.face_shape(axis);
        let fixed = &masks.fixed[axis];
        vel.c[axis]
            .par_chunks_mut(s[0])
            .zip(fixed.par_chunks(s[0]))
            .enumerate()
            .for_each(|(row, (out, fx))| {
                let j = row % s[1];
                let kk = row / s[1];
                for i in 0..s[0] {
                    if fx[i] != 0 {
                        continue;
                    }
                    let idx = [i, j, kk];
                    let f = idx[axis];
                    let cell = |c: [usize; 3]| -> f64 { p[d.cell(c[0], c[1], c[2])].into() };
                    let mut lo = idx;
                    let mut hi = idx;
                    let p_lo = if f > 0 {
                        lo[axis] = f - 1;
                        cell(lo)
                    } else if periodic[axis] {
                        lo[axis] = n[axis] - 1;
                        cell(lo)
                    } else {
                        0.0
                    };
                    let p_hi = if f < n[axis] {
                        cell(hi)
                    } else if periodic[axis] {
                        hi[axis] = 0;
                        cell(hi)
                    } else {
                        0.0
                    };
                    out[i] = (out[i] as f64 - k * (p_hi - p_lo)) as f32;
                }
            });
    }
}

/// Largest |∇·u| (1/s) over fluid cells.
pub fn max_divergence(vel: &MacVelocity, flags: &CellFlags) -> f64 {
    let d = vel.dims;
    let inv = 1.0 / d.dx as f64;
    (0..d.nz())
        .into_par_iter()
        .map(|k| {
            let mut m = 0.0f64;
            for j in 0..d.ny() {
                for i in 0..d.nx() {
                    if flags.is_solid(i, j, k) {
                        continue;
                    }
                    let div = (vel.c[0][d.face(0, i + 1, j, k)] - vel.c[0][d.face(0, i, j, k)]) as f64
                        + (vel.c[1][d.face(1, i, j + 1, k)] - vel.c[1][d.face(1, i, j, k)]) as f64
                        + (vel.c[2][d.face(2, i, j, k + 1)] - vel.c[2][d.face(2, i, j, k)]) as f64;
                    m = m.max((div * inv).abs());
                }
            }
            m
        })
        .reduce(|| 0.0, f64::max)
}
