//! No-slip fibers: an immersed-boundary coupling by multi-direct forcing.
//!
//! The fluid velocity at every Lagrangian point `X_l` of a fiber is made equal to the fiber's
//! velocity `V_l` there. The scheme is the direct forcing of Uhlmann (2005, *J. Comput. Phys.*
//! 209, eqs. 13–16) made exact by multi-direct-forcing iterations (Luo, Wang, Fan & Cen 2007,
//! *Phys. Rev. E* 76; placed in a projection method as Breugem 2012, *J. Comput. Phys.* 231,
//! §2.3, does):
//! 1. the fluid's prediction `u*` (advection, body forces and the last pressure impulse under the
//!    second-order splitting, viscosity, boundary conditions) is taken as it stands before the
//!    projection;
//! 2. `U_l = Σ_faces w_l u*` with Peskin's 4-point kernel ([`crate::grid::peskin_delta`]);
//! 3. the velocity corrections `q_l` (m/s) that make the interpolated velocity equal `V_l` at
//!    *every* point at once solve `A q = V − U`, `A_lm = Σ_open faces w_l w_m` (each point's
//!    correction is felt by its neighbours through the overlapping kernels); `u* += Σ_l q_l w_l`
//!    on the open faces;
//! 4. the projection then makes the forced field divergence free.
//!
//! Which iterations, and why: Luo's iterations are Richardson steps on `A q = V − U` (spread the
//! remaining slip, interpolate, repeat). Here the same interpolate/spread pairs run as conjugate
//! gradients preconditioned by each point's gain `g_l = (A·1)_l` ([`forcing`]), the way Taira &
//! Colonius (2007) solve their force system: the first step is Uhlmann's forcing with the
//! Lagrangian volume chosen point by point, and the later steps converge on the ill-conditioned
//! modes at a fiber's ends and a plate's edges, where Richardson steps barely move (measured on a
//! plate across a stream: 10 Richardson steps leave 3% of the stream speed there). Each solve
//! starts from the last step's corrections when the points are the same (kept in the state, so
//! a resumed run continues bitwise), so a steady or slowly changing boundary is
//! solved to round-off over a few steps with [`ImmersedBoundaryParams::iterations`] per step.
//! Direct forcing has no stiffness constant and no time-step limit of its own (the feedback
//! forcing of Huang, Shin & Sung 2007 needs gains tuned to the flow and a smaller dt), and since
//! the prediction already holds the previous pressure gradient, the projection afterwards changes
//! only the pressure increment: the no-slip survives it (`tests/immersed_boundary_no_slip.rs`).
//!
//! Lagrangian points are ~`spacing`·dx apart along each fiber, resampled from the particles
//! ([`lagrangian`]), whatever their number. Momentum: the fluid receives `ρ dx³ Σ q w` on the open
//! faces, the walls what fell on fixed faces, and the fiber exactly the opposite of what each
//! point spread (`−ρ dx³ Σ_faces q_l w_l`, the increments summed as applied), handed to its two
//! particles with the weights that interpolated its velocity; the impulse goes into [`crate::fibers::FiberWorkspace::impulse`], which the fiber
//! integrator applies (pinned and driven particles pass it to their drive). Fibers with free
//! particles are coupled strongly ([`strong_coupling`]): the velocity the fluid is forced to is
//! the fibers' velocity *after* their implicit step with the exchange, solved together with the
//! corrections (after Goza & Colonius 2017), which keeps fibers far lighter than the fluid their
//! kernels move, ρ·dx² per unit length, stable (`tests/immersed_boundary_light_fibers.rs`: a
//! free filament of 0.25 ρ·dx² per length in a stream, which the weak exchange throws off in
//! one step; the flapping filament of the gallery). Fully prescribed fibers keep the weak
//! exchange ([`force_with`] without a response), which for them is the same.

pub mod forcing;
pub mod lagrangian;
pub mod strong_coupling;

use super::{CouplingMode, CouplingParams, CouplingStats};
use crate::fibers::FiberSet;
use crate::grid::peskin_delta::Peskin4Nodes;
use crate::grid::{DomainBoundaries, FaceMasks, MacVelocity};
use lagrangian::LagrangianPoints;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How fibers and fluid exchange momentum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum CouplingMethod {
    /// The drag laws of the fiber materials: the fluid may slip through a fiber (hair, kelp).
    #[default]
    Drag,
    /// No-slip immersed boundary by multi-direct forcing (this module); the drag laws are unused.
    ImmersedBoundary,
}

/// Parameters of the immersed-boundary forcing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImmersedBoundaryParams {
    /// Conjugate-gradient iterations of the forcing per (sub)step (1..=100). Default 3.
    pub iterations: usize,
    /// Spacing of the Lagrangian points along a fiber, in cells (> 0). Default 1.
    pub spacing: f32,
}

impl Default for ImmersedBoundaryParams {
    fn default() -> Self {
        Self {
            iterations: 3,
            spacing: 1.0,
        }
    }
}

impl ImmersedBoundaryParams {
    /// At least one iteration; a spacing in (0, 2] cells (wider, the kernels of neighbouring
    /// points no longer overlap and the fluid passes between them).
    pub fn validate(&self) -> crate::validate::Checked {
        use crate::validate::ParamError;
        if self.iterations == 0 || self.iterations > 100 {
            let msg = format!("must be in 1..=100 (got {})", self.iterations);
            return Err(ParamError::new("iterations", msg));
        }
        if !(self.spacing > 0.0 && self.spacing <= 2.0) {
            let msg = format!("must be in (0, 2] cells (got {})", self.spacing);
            return Err(ParamError::new("spacing", msg));
        }
        Ok(())
    }
}

/// What one forcing stage did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImmersedBoundaryStats {
    /// Lagrangian points.
    pub points: usize,
    /// Forcing iterations.
    pub iterations: usize,
    /// Largest slip |U_l − V_l| (m/s) over the points before the forcing.
    pub max_slip_before: f64,
    /// Largest slip |U_l − V_l| (m/s) over the points after the forcing (before the projection).
    pub max_slip_after: f64,
    /// The impulses exchanged (N·s): fibers, fluid's open faces, fixed faces.
    pub exchanged: CouplingStats,
    /// Per fiber, the impulse (N·s) its points received, summed in f64 as spread (the same as its
    /// particles' impulses, without their single-precision rounding).
    #[serde(default)]
    pub fiber_impulse: Vec<[f64; 3]>,
}

/// Scratch of the forcing, sized on first use (nothing is allocated under the drag method).
#[derive(Clone, Debug, Default)]
pub struct ImmersedBoundaryWorkspace {
    /// The Lagrangian points of the current (sub)step.
    pub points: LagrangianPoints,
    /// Per component, a face field kept at zero between uses (the gains' scratch).
    load: [Vec<f32>; 3],
}

impl ImmersedBoundaryWorkspace {
    /// Bytes of heap memory held.
    pub fn bytes(&self) -> usize {
        4 * self.load.iter().map(Vec::capacity).sum::<usize>() + 40 * self.points.pos.capacity()
    }
}

/// Whether `params` select the immersed-boundary forcing (and do not switch the coupling off).
pub fn active(params: &CouplingParams) -> bool {
    params.method == CouplingMethod::ImmersedBoundary && params.mode != CouplingMode::Off
}

/// The `immersed_boundary` stage: force the predicted velocity `vel` to the fibers' velocity at
/// their Lagrangian points (before the projection), add the opposite impulse to the fibers'
/// particles in `impulse` (N·s, indexed like the particles), and restore the periodic copies.
/// `last` holds the previous solve's corrections (its start when the point count is the same)
/// and receives this one's; `density` ρ (kg/m³). The fibers' velocity is solved together with
/// the forcing when their `response` to the exchange is given ([`strong_coupling`]: stable for
/// light free fibers); without it the fluid is forced to the fibers' present velocity (the weak
/// exchange, the same for fully prescribed fibers). Does nothing (and returns empty stats)
/// unless [`active`].
#[allow(clippy::too_many_arguments)]
pub fn force_with(
    fibers: &FiberSet,
    impulse: &mut [[f32; 3]],
    vel: &mut MacVelocity,
    last: &mut Vec<[f32; 3]>,
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    params: &CouplingParams,
    density: f32,
    response: Option<&mut strong_coupling::FiberResponse>,
    ws: &mut ImmersedBoundaryWorkspace,
) -> ImmersedBoundaryStats {
    let mut stats = ImmersedBoundaryStats::default();
    if !active(params) || fibers.pos.is_empty() {
        return stats;
    }
    let dims = vel.dims;
    let periodic = bc.periodic_axes();
    let ib = &params.immersed_boundary;
    ws.points.resample(fibers, ib.spacing * dims.dx);
    for (a, l) in ws.load.iter_mut().enumerate() {
        l.resize(dims.faces(a), 0.0);
    }
    let pts = &ws.points;
    let nodes: Vec<Peskin4Nodes> = pts
        .pos
        .par_iter()
        .map(|x| Peskin4Nodes::new(&dims, *x, periodic))
        .collect();
    let st = forcing::Stencils::new(&nodes, &dims, masks, &mut ws.load);
    let slip_of = |u: &[[f32; 3]], target: &[[f32; 3]]| -> (Vec<[f32; 3]>, f64) {
        let s: Vec<[f32; 3]> = u
            .iter()
            .zip(target)
            .map(|(u, v)| std::array::from_fn(|a| v[a] - u[a]))
            .collect();
        let m = s.iter().map(|d| crate::fibers::norm(*d) as f64).fold(0.0, f64::max);
        (s, m)
    };
    let cell_mass = (density * dims.dx * dims.dx * dims.dx) as f64;
    let v_free = match &response {
        Some(r) => strong_coupling::at_points(pts, &r.free),
        None => pts.vel.clone(),
    };
    let (slip, first) = slip_of(&forcing::interpolate_all(vel, &nodes), &v_free);
    stats.max_slip_before = first;
    let start = (last.len() == pts.len()).then_some(&last[..]);
    let (q, target) = match response {
        Some(r) => {
            let (its, load) = (ib.iterations, &mut ws.load);
            let c = strong_coupling::corrections(&st, &slip, &v_free, start, its, load, pts, cell_mass, r);
            (c.q, c.target)
        }
        None => {
            let q = forcing::corrections(&st, &slip, start, ib.iterations, &mut ws.load);
            (q, v_free)
        }
    };
    let sums = forcing::spread_all(vel, masks, &nodes, &q);
    stats.max_slip_after = slip_of(&forcing::interpolate_all(vel, &nodes), &target).1;
    crate::fluid::boundary::enforce(vel, masks, bc);
    // Each point's impulse is minus exactly what it spread (fluid and walls together).
    let point_impulse: Vec<[f64; 3]> = sums.per_point.iter().map(|t| t.map(|v| -cell_mass * v)).collect();
    pts.add_to_particles(&point_impulse, impulse);
    stats.fiber_impulse = pts
        .offsets
        .windows(2)
        .map(|w| {
            point_impulse[w[0]..w[1]]
                .iter()
                .fold([0.0f64; 3], |s, j| std::array::from_fn(|a| s[a] + j[a]))
        })
        .collect();
    for a in 0..3 {
        stats.exchanged.impulse_on_fibers[a] = point_impulse.iter().map(|j| j[a]).sum();
        stats.exchanged.impulse_on_fluid[a] = cell_mass * sums.open[a];
        stats.exchanged.impulse_on_walls[a] = cell_mass * sums.fixed[a];
    }
    (stats.points, stats.iterations) = (pts.len(), ib.iterations);
    *last = q;
    stats
}
