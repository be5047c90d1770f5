//! Pressure projection: make the velocity divergence-free.
//!
//! Solves the pressure Poisson equation `∇²p = (ρ/dt)·∇·u*` on fluid cells with Neumann
//! conditions on fixed faces (walls, inflow, obstacles), Dirichlet `p = 0` on outflow faces and
//! wrap-around on periodic axes, then subtracts `(dt/ρ)·∇p` from every non-fixed face.
//! Pressure is in Pa. Solvers ([`PressureSolver`]): multigrid-preconditioned CG (default), CG with
//! a simple preconditioner, and the original system's Gauss–Seidel/SOR relaxation.
//! (OWNED BY THE PRESSURE WORK: this file currently holds the interface only.)

use crate::error::SimResult;
use crate::grid::{CellFlags, DomainBoundaries, FaceMasks, MacVelocity};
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

/// Solver scratch (never serialized): residual/search vectors, multigrid hierarchy, cell layout.
#[derive(Debug, Default)]
pub struct PressureWorkspace {}

impl PressureWorkspace {
    /// Build the workspace for a grid, its obstacles and boundaries.
    pub fn new(_flags: &CellFlags, _masks: &FaceMasks, _bc: &DomainBoundaries) -> Self {
        Self {}
    }
    /// Bytes of heap memory held.
    pub fn bytes(&self) -> usize {
        0
    }
}

/// Project `vel` onto divergence-free fields. `pressure` (Pa, one value per cell) is the warm
/// start on entry and the solution on exit. Fixed faces are never modified.
#[allow(clippy::too_many_arguments)]
pub fn project(
    _vel: &mut MacVelocity,
    _pressure: &mut [f32],
    _flags: &CellFlags,
    _masks: &FaceMasks,
    _bc: &DomainBoundaries,
    _density: f32,
    _dt: f32,
    _params: &PressureParams,
    _ws: &mut PressureWorkspace,
) -> SimResult<SolveStats> {
    todo!("pressure projection")
}

/// Largest |∇·u| (1/s) over fluid cells.
pub fn max_divergence(vel: &MacVelocity, flags: &CellFlags) -> f64 {
    use rayon::prelude::*;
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
