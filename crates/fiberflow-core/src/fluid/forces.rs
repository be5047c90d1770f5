//! Body forces: a uniform acceleration `g` (gravity, buoyancy, a driving pressure gradient; m/s²)
//! plus the per-face force-density accumulator (m/s², i.e. force per unit mass of fluid) that the
//! coupling and users write into. Explicit Euler: `u += dt·(g_axis + f)` on every face that is not
//! fixed. The accumulator is cleared afterwards.

use crate::fluid::FluidGeometry;
use crate::grid::{FaceMasks, MacVelocity};
use rayon::prelude::*;

/// Apply `gravity` and the accumulated `force` (m/s²) for `dt` seconds, then zero `force`.
pub fn apply_body_forces(
    vel: &mut MacVelocity,
    force: &mut MacVelocity,
    masks: &FaceMasks,
    gravity: [f32; 3],
    dt: f32,
) {
    for axis in 0..3 {
        let g = gravity[axis];
        vel.c[axis]
            .par_iter_mut()
            .zip(force.c[axis].par_iter_mut())
            .zip(masks.fixed[axis].par_iter())
            .for_each(|((u, f), &fx)| {
                if fx == 0 {
                    *u += dt * (g + *f);
                }
                *f = 0.0;
            });
    }
}

/// Second-order pressure splitting (an incremental pressure-correction step, cf. van Kan 1986,
/// adapted to semi-Lagrangian advection): the velocity that is advected gets half of the last
/// step's pressure impulse, `u −= (dt/2ρ)∇pⁿ⁻¹`, so that the pressure acts at the midpoint of each
/// trajectory instead of only at its end; the projection then supplies the other half at the
/// arrival point. Removes the O(dt) energy error of plain Chorin splitting in vortical flow.
/// `pressure` is halved here (it becomes the projection's warm start for that half) and doubled
/// back after the projection, so it is always in Pa.
pub fn pressure_predictor(vel: &mut MacVelocity, pressure: &mut [f32], geom: &FluidGeometry, density: f32, dt: f32) {
    let k = 0.5 * dt as f64 / (density as f64 * vel.dims.dx as f64);
    crate::fluid::project::apply_gradient(vel, pressure, &geom.masks, &geom.bc, k);
    crate::fluid::boundary::sync_periodic(vel, &geom.bc);
    pressure.par_iter_mut().for_each(|p| *p *= 0.5);
}
