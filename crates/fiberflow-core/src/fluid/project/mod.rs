//! Pressure projection: make the velocity divergence-free.
//!
//! Solves the pressure Poisson equation `∇²p = (ρ/dt)·∇·u*` on fluid cells with Neumann
//! conditions on fixed faces (walls, inflow, obstacles), Dirichlet `p = 0` on outflow faces and
//! wrap-around on periodic axes, then subtracts `(dt/ρ)·∇p` from every non-fixed face.
//! Pressure is in Pa. Solvers ([`PressureSolver`]): multigrid-preconditioned CG (default), CG with
//! a simple preconditioner, and the original system's Gauss–Seidel/SOR relaxation.
//!
//! Discretization (see `poisson.rs`): for a fluid cell `c`,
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
pub(crate) use poisson::{dot_lanes, keep_if_bit};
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

/// [`project`], solving for the pressure or for an increment over it.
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
    let (bb, max_u) = divergence_rhs(vel, fine, scale, r);
    let means = null.means(fine, r);
    let bnorm = if null.is_singular() {
        null.remove_mean(fine, r);
        dot(r, r).sqrt()
    } else {
        bb.sqrt()
    };
    if bnorm == 0.0 {
        // Already divergence-free: no gradient to apply (zero up to a constant on closed domains).
        if unknown == PressureUnknown::Pressure {
            pressure.par_iter_mut().for_each(|p| *p = 0.0);
        }
        return Ok(SolveStats {
            iterations: 0,
            residual: 0.0,
            converged: true,
            target: params.tolerance,
        });
    }
    if !bnorm.is_finite() {
        // Non-finite velocity: leave it for the caller's finiteness check, which names the step.
        return Ok(SolveStats {
            iterations: 0,
            residual: f64::NAN,
            converged: false,
            target: params.tolerance,
        });
    }
    match unknown {
        PressureUnknown::Pressure => {
            x.par_iter_mut()
                .zip(pressure.par_iter())
                .for_each(|(x, &p)| *x = p as f64);
            null.remove_mean(fine, x);
        }
        PressureUnknown::Increment => x.par_iter_mut().for_each(|x| *x = 0.0),
    }
    // Round-off floor: f32 velocities carry flux errors of ~1e-7·max|u| per cell, so a residual
    // below `FLOOR·scale·max|u|·√N` (an RMS divergence of FLOOR·max|u|/dx) is unreachable and
    // chasing it only amplifies round-off. The relative tolerance applies above that floor.
    const FLOOR: f64 = 1e-6;
    let floor = if params.stop_at_round_off {
        FLOOR * scale as f64 * max_u as f64 * (fine.cells() as f64).sqrt()
    } else {
        0.0
    };
    if bnorm <= floor {
        return Ok(SolveStats {
            iterations: 0,
            residual: bnorm / floor * FLOOR,
            converged: true,
            target: floor / bnorm,
        });
    }
    let tol = params.tolerance.max(floor / bnorm);
    let cap = params.max_iterations.max(1);
    let stats = {
        let vel = &*vel;
        let true_residual = |x: &[f64], out: &mut [f32]| residual_from_velocity(vel, fine, scale, null, &means, x, out);
        // A warm start worse than zero (e.g. the pressure of an impulsive projection at a much
        // smaller dt) is dropped: starting from it would only cost accuracy and iterations.
        // From a zero increment the residual is `b`, already in `r`.
        let mut rr0 = bnorm * bnorm;
        if unknown == PressureUnknown::Pressure {
            rr0 = true_residual(x, r);
            if rr0 > bnorm * bnorm {
                x.par_iter_mut().for_each(|v| *v = 0.0);
                rr0 = true_residual(x, r);
            }
        }
        match params.solver {
            PressureSolver::Pcg => {
                let v = CgVectors { r, d, q, z };
                pcg::solve(fine, null, x, v, true_residual, rr0, bnorm, tol, cap, |r, z, _| {
                    jacobi(fine, r, z)
                })
            }
            PressureSolver::Mgpcg => {
                let v = CgVectors { r, d, q, z };
                pcg::solve(fine, null, x, v, true_residual, rr0, bnorm, tol, cap, |r, z, q| {
                    mg.precondition(fine, r, z, q)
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
                rr0,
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

/// Row `(j, k)` of the right-hand side `b_c = −scale · Σ_faces u·n` (`n` outward) into `out`,
/// for every cell of the row (solid cells included; callers mask them).
#[inline]
pub(crate) fn rhs_row(vel: &MacVelocity, scale: f32, j: usize, k: usize, out: &mut [f32]) {
    let d = vel.dims;
    let n0 = d.n[0];
    let u0 = d.face(0, 0, j, k);
    let (v0, v1) = (d.face(1, 0, j, k), d.face(1, 0, j + 1, k));
    let (w0, w1) = (d.face(2, 0, j, k), d.face(2, 0, j, k + 1));
    let u = &vel.c[0][u0..u0 + n0 + 1];
    let (vl, vh) = (&vel.c[1][v0..v0 + n0], &vel.c[1][v1..v1 + n0]);
    let (wl, wh) = (&vel.c[2][w0..w0 + n0], &vel.c[2][w1..w1 + n0]);
    for (i, o) in out[..n0].iter_mut().enumerate() {
        let flux = (u[i + 1] - u[i]) + (vh[i] - vl[i]) + (wh[i] - wl[i]);
        *o = -scale * flux;
    }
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
    let singular = null.is_singular();
    let partial: Vec<f64> = out
        .par_chunks_mut(nx * ny)
        .enumerate()
        .map_init(
            || (vec![0.0f32; nx], vec![0.0f64; nx]),
            |(b, ax), (k, o)| {
                let mut s = 0.0f64;
                for j in 0..ny {
                    rhs_row(vel, scale, j, k, b);
                    level.row_ax64(x, j, k, ax);
                    let base = nx * (j + ny * k);
                    let m = &level.mask[base..base + nx];
                    let orow = &mut o[nx * j..nx * (j + 1)];
                    if singular {
                        for i in 0..nx {
                            orow[i] = if m[i] & FLUID != 0 {
                                let off = null.offset(means, level, base + i);
                                (b[i] as f64 - off - ax[i]) as f32
                            } else {
                                0.0
                            };
                        }
                    } else {
                        // Branch-free (vectorizable): solid cells select 0.
                        for (((o, &m), &b), &ax) in orow.iter_mut().zip(m).zip(b.iter()).zip(ax.iter()) {
                            let r = (b as f64 - ax) as f32;
                            *o = if m & FLUID != 0 { r } else { 0.0 };
                        }
                    }
                    s += dot_lanes(orow, orow);
                }
                s
            },
        )
        .collect();
    partial.iter().sum()
}

/// `b_c = −scale · Σ_faces u·n` over fluid cells (`n` outward), 0 in solid cells. Returns
/// `(‖b‖², max |u|)` from the same pass (per-slab partial sums in slab order: deterministic;
/// every face is read by some cell row, so the maximum is over all faces).
fn divergence_rhs(vel: &MacVelocity, level: &Level, scale: f32, b: &mut [f32]) -> (f64, f32) {
    let d = vel.dims;
    let [nx, ny, _] = d.n;
    let partial: Vec<(f64, f32)> = b
        .par_chunks_mut(nx * ny)
        .enumerate()
        .map(|(k, out)| {
            let (mut sq, mut max) = (0.0f64, 0.0f32);
            for (j, row) in out.chunks_exact_mut(nx).enumerate() {
                rhs_row(vel, scale, j, k, row);
                let base = nx * (j + ny * k);
                for (o, &m) in row.iter_mut().zip(&level.mask[base..base + nx]) {
                    *o = if m & FLUID != 0 { *o } else { 0.0 };
                }
                sq += dot_lanes(row, row);
                let u0 = d.face(0, 0, j, k);
                let (v0, w0) = (d.face(1, 0, j, k), d.face(2, 0, j, k));
                let rows = [
                    &vel.c[0][u0..u0 + nx + 1],
                    &vel.c[1][v0..v0 + nx],
                    &vel.c[1][v0 + nx..v0 + 2 * nx],
                    &vel.c[2][w0..w0 + nx],
                    &vel.c[2][w0 + nx * ny..w0 + nx * ny + nx],
                ];
                for r in rows {
                    max = max.max(crate::grid::mac::max_abs_finite(r).0);
                }
            }
            (sq, max)
        })
        .collect();
    partial.iter().fold((0.0, 0.0), |acc, p| (acc.0 + p.0, acc.1.max(p.1)))
}

/// `u −= k·(p_hi − p_lo)` on every non-fixed face (`k = dt/(ρ·dx)` for a pressure in Pa); outside an
/// open face the pressure is 0, periodic axes wrap. Row by row: a face row's two cell rows are
/// found once, so the inner loop is a plain difference.
pub(crate) fn apply_gradient<T: Copy + Into<f64> + Sync>(
    vel: &mut MacVelocity,
    p: &[T],
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    k: f64,
) {
    apply_forcing_and_gradient(vel, p, masks, bc, k, None, None);
}

/// Body forces fused into [`apply_gradient`]: `u += h·(g_axis + f)` on each non-fixed face just
/// before its gradient update (the same f32 operations as the two passes one after the other).
#[derive(Clone, Copy)]
pub(crate) struct Forcing<'a> {
    /// The per-face force-density accumulator `f` (m/s²).
    pub force: &'a MacVelocity,
    pub gravity: [f32; 3],
    /// Time over which the forces act (s).
    pub h: f32,
}

/// The row kernel of [`apply_forcing_and_gradient`], also run by the advection on each row it has
/// just written: `u += h·(g_axis + f)` (with a forcing), then `u −= k·(p_hi − p_lo)`, on the
/// non-fixed faces of one face row.
pub(crate) struct GradientRows<'a, T> {
    p: &'a [T],
    masks: &'a FaceMasks,
    dims: GridDims,
    periodic: [bool; 3],
    k: f64,
    forcing: Option<Forcing<'a>>,
}

impl<'a, T: Copy + Into<f64> + Sync> GradientRows<'a, T> {
    pub fn new(
        p: &'a [T],
        masks: &'a FaceMasks,
        bc: &DomainBoundaries,
        dims: GridDims,
        k: f64,
        forcing: Option<Forcing<'a>>,
    ) -> Self {
        Self {
            p,
            masks,
            dims,
            periodic: bc.periodic_axes(),
            k,
            forcing,
        }
    }

    /// Face row `row` (along x) of component `axis`, `out` its values.
    pub fn row(&self, axis: usize, row: usize, out: &mut [f32]) {
        let d = self.dims;
        let (n, periodic, k, p) = (d.n, self.periodic, self.k, self.p);
        let s = d.face_shape(axis);
        let base = row * s[0];
        let fx = &self.masks.fixed[axis][base..base + s[0]];
        let cell_row = |j: usize, kk: usize| &p[d.cell(0, j, kk)..d.cell(0, j, kk) + n[0]];
        let j = row % s[1];
        let kk = row / s[1];
        // Branch-free inner loops (selects, so they vectorize): fixed faces keep their value.
        if let Some(Forcing { force, gravity, h }) = self.forcing {
            let (g, f) = (gravity[axis], &force.c[axis][base..base + s[0]]);
            for ((o, &f), &fx) in out.iter_mut().zip(f).zip(fx) {
                let forced = *o + h * (g + f);
                *o = if fx == 0 { forced } else { *o };
            }
        }
        let update = |o: &mut f32, fx: u8, p_lo: f64, p_hi: f64| {
            let v = (*o as f64 - k * (p_hi - p_lo)) as f32;
            *o = if fx == 0 { v } else { *o };
        };
        if axis == 0 {
            let pr = cell_row(j, kk);
            let n0 = n[0];
            let wrap = periodic[0];
            let edge = |i: usize| -> f64 {
                if wrap {
                    pr[if i == 0 { n0 - 1 } else { 0 }].into()
                } else {
                    0.0
                }
            };
            // Faces 1..n0−1 lie between cells i−1 and i; faces 0 and n0 on the domain sides.
            update(&mut out[0], fx[0], edge(0), pr[0].into());
            for ((o, &f), (lo, hi)) in out[1..n0]
                .iter_mut()
                .zip(&fx[1..n0])
                .zip(pr[..n0 - 1].iter().zip(&pr[1..n0]))
            {
                update(o, f, (*lo).into(), (*hi).into());
            }
            update(&mut out[n0], fx[n0], pr[n0 - 1].into(), edge(n0));
        } else {
            // Face index `f` along `axis`: between cell rows f−1 and f.
            let f = if axis == 1 { j } else { kk };
            let at = |g: usize| if axis == 1 { cell_row(g, kk) } else { cell_row(j, g) };
            let lo = if f > 0 {
                Some(at(f - 1))
            } else if periodic[axis] {
                Some(at(n[axis] - 1))
            } else {
                None
            };
            let hi = if f < n[axis] {
                Some(at(f))
            } else if periodic[axis] {
                Some(at(0))
            } else {
                None
            };
            match (lo, hi) {
                (Some(lo), Some(hi)) => {
                    for ((o, &f), (lo, hi)) in out.iter_mut().zip(fx).zip(lo.iter().zip(hi)) {
                        update(o, f, (*lo).into(), (*hi).into());
                    }
                }
                _ => {
                    for i in 0..s[0] {
                        let p_lo = lo.map_or(0.0, |r| r[i].into());
                        let p_hi = hi.map_or(0.0, |r| r[i].into());
                        update(&mut out[i], fx[i], p_lo, p_hi);
                    }
                }
            }
        }
    }
}

/// [`apply_gradient`], with the body forces of `forcing` (if any) applied first in the same pass;
/// with `from`, each row of `vel` is first copied from it (so `vel = from` forced, one pass).
pub(crate) fn apply_forcing_and_gradient<T: Copy + Into<f64> + Sync>(
    vel: &mut MacVelocity,
    p: &[T],
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    k: f64,
    forcing: Option<Forcing<'_>>,
    from: Option<&MacVelocity>,
) {
    let d = vel.dims;
    let rows = GradientRows::new(p, masks, bc, d, k, forcing);
    for axis in 0..3 {
        let s0 = d.face_shape(axis)[0];
        vel.c[axis].par_chunks_mut(s0).enumerate().for_each(|(row, out)| {
            if let Some(src) = from {
                out.copy_from_slice(&src.c[axis][row * s0..(row + 1) * s0]);
            }
            rows.row(axis, row, out);
        });
    }
}

/// Largest |∇·u| (1/s) over fluid cells.
pub fn max_divergence(vel: &MacVelocity, flags: &CellFlags) -> f64 {
    let d = vel.dims;
    let inv = 1.0 / d.dx as f64;
    let [nx, ny, _] = d.n;
    (0..d.nz())
        .into_par_iter()
        .map_init(
            || vec![0.0f32; nx],
            |row, k| {
                // max |flux| in f32 (a vectorizable select), scaled once: the same value as the
                // maximum of the f64 divergences (scaling by 1/dx is monotonic).
                let mut m = 0.0f32;
                for j in 0..ny {
                    rhs_row(vel, -1.0, j, k, row);
                    let base = nx * (j + ny * k);
                    for (&div, &solid) in row.iter().zip(&flags.solid[base..base + nx]) {
                        let a = if solid == 0 { div.abs() } else { 0.0 };
                        m = if a > m { a } else { m };
                    }
                }
                m as f64 * inv
            },
        )
        .reduce(|| 0.0, f64::max)
}
