//! Pressure projection: make the velocity divergence-free.
//!
//! Solves the pressure Poisson equation `∇²p = (ρ/dt)·∇·u*` on fluid cells with Neumann
//! conditions on fixed faces (walls, inflow, obstacles), Dirichlet `p = 0` on outflow faces and
//! wrap-around on periodic axes, then subtracts `(dt/ρ)·∇p` from every non-fixed face.
//! Pressure is in Pa. Solvers ([`PressureSolver`]): multigrid-preconditioned CG (default), CG with
//! a simple preconditioner, and the original system's Gauss–Seidel/SOR relaxation.

mod pcg;
mod poisson;
mod relaxation;

use crate::error::{invalid, SimResult};
use crate::fluid::boundary::sync_periodic;
use crate::grid::{CellFlags, DomainBoundaries, FaceMasks, GridDims, MacVelocity};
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
    null: NullSpace,
    b: Vec<f32>,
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
        let n = dims.cells();
        Self {
            dims,
            fine,
            null,
            b: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            q: vec![0.0; n],
            z: vec![0.0; n],
        }
    }
    /// Bytes of heap memory held.
    pub fn bytes(&self) -> usize {
        let v = [&self.b, &self.r, &self.d, &self.q, &self.z];
        self.fine.bytes() + self.null.bytes() + v.iter().map(|v| 4 * v.capacity()).sum::<usize>()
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
    if !(params.tolerance > 0.0) {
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
    divergence_rhs(vel, &ws.fine, scale, &mut ws.b);
    ws.null.remove_mean(&ws.fine, &mut ws.b);
    let bnorm = dot(&ws.b, &ws.b).sqrt();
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
    if ws.null.is_singular() {
        ws.null.remove_mean(&ws.fine, pressure);
    }
    let tol = params.tolerance;
    let cap = params.max_iterations.max(1);
    let PressureWorkspace {
        fine,
        null,
        b,
        r,
        d,
        q,
        z,
        ..
    } = ws;
    let stats = match params.solver {
        PressureSolver::Pcg | PressureSolver::Mgpcg => {
            let v = CgVectors { b, r, d, q, z };
            pcg::solve(fine, null, pressure, v, bnorm, tol, cap, |r, z, _| {
                jacobi(fine, r, z);
            })
        }
        PressureSolver::Relaxation => {
            relaxation::solve(fine, null, pressure, b, r, bnorm, tol, cap * 20, params.sor_omega)
        }
    };
    if null.is_singular() {
        null.remove_mean(fine, pressure);
    }
    apply_gradient(
        vel,
        pressure,
        masks,
        bc,
        (dt as f64 / (density as f64 * dx as f64)) as f32,
    );
    sync_periodic(vel, bc);
    Ok(stats)
}

/// `b_c = −scale · Σ_faces u·n` over fluid cells (`n` outward), 0 in solid cells.
fn divergence_rhs(vel: &MacVelocity, level: &Level, scale: f32, b: &mut [f32]) {
    let d = vel.dims;
    let [nx, ny, _] = d.n;
    let (u, v, w) = (&vel.c[0], &vel.c[1], &vel.c[2]);
    b.par_chunks_mut(nx * ny).enumerate().for_each(|(k, out)| {
        for j in 0..ny {
            let u0 = d.face(0, 0, j, k);
            let v0 = d.face(1, 0, j, k);
            let v1 = d.face(1, 0, j + 1, k);
            let w0 = d.face(2, 0, j, k);
            let w1 = d.face(2, 0, j, k + 1);
            let m = &level.mask[nx * (j + ny * k)..nx * (j + ny * k) + nx];
            for i in 0..nx {
                let flux = (u[u0 + i + 1] - u[u0 + i]) + (v[v1 + i] - v[v0 + i]) + (w[w1 + i] - w[w0 + i]);
                out[i + nx * j] = if m[i] & FLUID != 0 { -scale * flux } else { 0.0 };
            }
        }
    });
}

/// `u −= k·(p_hi − p_lo)` on every non-fixed face (`k = dt/(ρ dx)`); ghosts outside an open face
/// hold 0 Pa, periodic axes wrap.
fn apply_gradient(vel: &mut MacVelocity, p: &[f32], masks: &FaceMasks, bc: &DomainBoundaries, k: f32) {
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
                    let cell = |c: [usize; 3]| p[d.cell(c[0], c[1], c[2])];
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
                    out[i] -= k * (p_hi - p_lo);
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
