//! Pressure projection: make the velocity divergence-free.
//!
//! Solves the pressure Poisson equation `∇²p = (ρ/dt)·∇·u*` on fluid cells with Neumann
//! conditions on fixed faces (walls, inflow, obstacles), Dirichlet `p = 0` on outflow faces and
//! wrap-around on periodic axes, then subtracts `(dt/ρ)·∇p` from every non-fixed face.
//! Pressure is in Pa. Solvers ([`PressureSolver`]): multigrid-preconditioned CG (default), CG with
//! a simple preconditioner, and the original system's Gauss–Seidel/SOR relaxation.
//!
//! Discretization (see the `poisson` module): for a fluid cell `c`,
//! `Σ_{non-fixed faces} (p_c − p_nbr) = −(ρ dx/dt)·Σ_faces u*·n`, with `p_nbr = 0` beyond an
//! outflow face; the update `u −= (dt/(ρ dx))·(p_hi − p_lo)` on every non-fixed face then makes
//! the discrete divergence of every fluid cell vanish (to the solver tolerance). A fluid region
//! without an outflow face (closed or periodic box, sealed chamber) has the constants as null
//! space: the right-hand side is projected onto the range (its mean over the region removed) and
//! so is the pressure.
//!
//! Precision: fields and solver vectors are f32, every reduction f64 over fixed chunks (bitwise
//! the same for any thread count), and the pressure iterate is f64 (one vector) with residuals
//! recomputed from it, so tolerances well below f32 round-off of a smooth pressure are reached.
//!
//! Layout ([`PressureWorkspace`]): one byte per cell (open faces + fluid), the f64 iterate, four
//! f32 CG vectors and the multigrid levels: about 27 bytes per cell in all.

mod gradient;
mod mgpcg;
mod pcg;
mod poisson;
mod relaxation;
mod rhs;
mod solver;

use crate::error::SimResult;
use crate::fluid::boundary::sync_periodic;
use crate::grid::{CellFlags, DomainBoundaries, FaceMasks, GridDims, MacVelocity};
pub(crate) use gradient::apply_gradient;
use mgpcg::Hierarchy;
use pcg::CgVectors;
use poisson::{dot, Level, NullSpace};
use rayon::prelude::*;
pub use rhs::max_divergence;
pub(crate) use rhs::rhs_row;
use rhs::{divergence_rhs, residual_from_velocity};
use serde::{Deserialize, Serialize};
use solver::{JacobiPcg, Mgpcg, PoissonProblem, PoissonSolver, Sor};

/// Which linear solver the projection uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum PressureSolver {
    /// Conjugate gradient preconditioned by a geometric multigrid V-cycle (McAdams et al. 2010).
    #[default]
    Mgpcg,
    /// Conjugate gradient with the Jacobi (diagonal) preconditioner.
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
    /// Stop at the f32 round-off floor of the right-hand side when it lies above `tolerance`
    /// (see [`project`]). Default true; false makes every solve go to `tolerance` itself.
    #[serde(default = "yes")]
    pub stop_at_round_off: bool,
}

fn yes() -> bool {
    true
}

impl Default for PressureParams {
    fn default() -> Self {
        Self {
            solver: PressureSolver::Mgpcg,
            tolerance: 1e-5,
            max_iterations: 500,
            sor_omega: 1.7,
            stop_at_round_off: true,
        }
    }
}

/// What one solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Iterations taken (CG iterations, or SOR sweeps).
    pub iterations: usize,
    /// Final relative residual ‖r‖₂/‖b‖₂.
    pub residual: f64,
    /// Whether the tolerance was reached within the cap.
    pub converged: bool,
    /// The relative tolerance the solve aimed at: the requested one, raised to the f32 round-off
    /// floor of the right-hand side where that is larger (see `project`).
    #[serde(default)]
    pub target: f64,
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

/// What [`project_with`] solves for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PressureUnknown {
    /// The pressure itself: `pressure` is the warm start on entry and the solution on exit.
    Pressure,
    /// An increment over `pressure`, whose impulse the caller has already applied to `vel` (the
    /// second-order splitting, [`crate::fluid::forces::half_step_forcing`]): the solve starts
    /// from a zero increment and adds the result to `pressure`.
    Increment,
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
    project_with(
        vel,
        pressure,
        flags,
        masks,
        bc,
        density,
        dt,
        params,
        ws,
        PressureUnknown::Pressure,
    )
}

/// [`project`], solving for the pressure or for an increment over it. The parameters are those
/// [`crate::SimParams::validate`] accepts; `dt > 0`.
#[allow(clippy::too_many_arguments)]
pub fn project_with(
    vel: &mut MacVelocity,
    pressure: &mut [f32],
    flags: &CellFlags,
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    density: f32,
    dt: f32,
    params: &PressureParams,
    ws: &mut PressureWorkspace,
    unknown: PressureUnknown,
) -> SimResult<SolveStats> {
    let dims = flags.dims;
    assert_eq!(
        vel.dims.n, dims.n,
        "pressure projection: velocity and cell grids differ"
    );
    assert_eq!(
        pressure.len(),
        dims.cells(),
        "pressure projection: one pressure per cell"
    );
    if ws.dims.n != dims.n {
        *ws = PressureWorkspace::new(flags, masks, bc);
    }
    // A p = −(ρ dx/dt) Σ_faces u*·n  (see the `poisson` module); the gradient update uses k = dt/(ρ dx).
    let scale = (density as f64 * dims.dx as f64 / dt as f64) as f32;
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
    let (bb, max_u) = divergence_rhs(vel, fine, scale, r);
    let means = null.means(fine, r);
    let bnorm = if null.is_singular() {
        null.remove_mean(fine, r);
        dot(r, r).sqrt()
    } else {
        bb.sqrt()
    };
    let (tol, done) = target(params, bnorm, scale, max_u, fine.cells());
    if let Some(stats) = done {
        if bnorm == 0.0 && unknown == PressureUnknown::Pressure {
            // Already divergence-free: zero pressure (up to a constant on closed domains).
            pressure.par_iter_mut().for_each(|p| *p = 0.0);
        }
        return Ok(stats);
    }
    warm_start(x, pressure, unknown, fine, null);
    let v = CgVectors { r, d, q, z };
    let stats = solve(vel, fine, null, mg, scale, &means, x, v, bnorm, tol, params, unknown);
    null.remove_mean(fine, x);
    apply_gradient(vel, x, masks, bc, dt as f64 / (density as f64 * dims.dx as f64));
    sync_periodic(vel, bc);
    match unknown {
        PressureUnknown::Pressure => pressure
            .par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(p, &x)| *p = x as f32),
        PressureUnknown::Increment => pressure
            .par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(p, &x)| *p = (x + *p as f64) as f32),
    }
    Ok(stats)
}

/// Solve for `x` from its warm start with the solver of `params`; `v.r` holds `b` (the right-hand
/// side of `vel`, scaled by `scale`, projected by `means`), of norm `bnorm`.
#[allow(clippy::too_many_arguments)]
fn solve(
    vel: &MacVelocity,
    fine: &Level,
    null: &NullSpace,
    mg: &mut Hierarchy,
    scale: f32,
    means: &[f64],
    x: &mut [f64],
    v: CgVectors<'_>,
    bnorm: f64,
    tol: f64,
    params: &PressureParams,
    unknown: PressureUnknown,
) -> SolveStats {
    let true_residual = |x: &[f64], out: &mut [f32]| residual_from_velocity(vel, fine, scale, null, means, x, out);
    // A warm start worse than zero (e.g. the pressure of an impulsive projection at a much
    // smaller dt) is dropped: starting from it would only cost accuracy and iterations.
    // From a zero increment the residual is `b`, already in `r`.
    let mut rr0 = bnorm * bnorm;
    if unknown == PressureUnknown::Pressure {
        rr0 = true_residual(x, v.r);
        if rr0 > bnorm * bnorm {
            x.par_iter_mut().for_each(|v| *v = 0.0);
            rr0 = true_residual(x, v.r);
        }
    }
    let problem = PoissonProblem {
        level: fine,
        null,
        true_residual,
        rr0,
        bnorm,
        tol,
        max_iterations: params.max_iterations.max(1),
    };
    match params.solver {
        PressureSolver::Mgpcg => Mgpcg(mg).solve(&problem, x, v),
        PressureSolver::Pcg => JacobiPcg.solve(&problem, x, v),
        PressureSolver::Relaxation => Sor(params.sor_omega).solve(&problem, x, v),
    }
}

/// The relative tolerance of a solve whose right-hand side has norm `bnorm`, and the result
/// without a solve where none is needed: `b = 0` (already divergence-free), `b` not finite (left
/// for the caller's finiteness check, which names the step), or `b` at the round-off floor.
///
/// Round-off floor: f32 velocities carry flux errors of ~1e-7·max|u| per cell, so a residual
/// below `FLOOR·scale·max|u|·√N` (an RMS divergence of FLOOR·max|u|/dx) is unreachable and
/// chasing it only amplifies round-off. The relative tolerance applies above that floor.
fn target(params: &PressureParams, bnorm: f64, scale: f32, max_u: f32, cells: usize) -> (f64, Option<SolveStats>) {
    const FLOOR: f64 = 1e-6;
    let stats = |residual: f64, converged: bool, target: f64| SolveStats {
        iterations: 0,
        residual,
        converged,
        target,
    };
    if bnorm == 0.0 {
        return (params.tolerance, Some(stats(0.0, true, params.tolerance)));
    }
    if !bnorm.is_finite() {
        return (params.tolerance, Some(stats(f64::NAN, false, params.tolerance)));
    }
    let floor = if params.stop_at_round_off {
        FLOOR * scale as f64 * max_u as f64 * (cells as f64).sqrt()
    } else {
        0.0
    };
    if bnorm <= floor {
        return (floor / bnorm, Some(stats(bnorm / floor * FLOOR, true, floor / bnorm)));
    }
    (params.tolerance.max(floor / bnorm), None)
}

/// The iterate's start: the previous pressure (its null-space mean removed), or a zero increment.
fn warm_start(x: &mut [f64], pressure: &[f32], unknown: PressureUnknown, fine: &Level, null: &NullSpace) {
    match unknown {
        PressureUnknown::Pressure => {
            x.par_iter_mut()
                .zip(pressure.par_iter())
                .for_each(|(x, &p)| *x = p as f64);
            null.remove_mean(fine, x);
        }
        PressureUnknown::Increment => x.par_iter_mut().for_each(|x| *x = 0.0),
    }
}
