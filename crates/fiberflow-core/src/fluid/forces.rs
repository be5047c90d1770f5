//! Body forces: a uniform acceleration `g` (gravity, buoyancy, a driving pressure gradient; m/s²)
//! plus the per-face force-density accumulator (m/s², i.e. force per unit mass of fluid) that the
//! coupling and users write into. Explicit Euler: `u += dt·(g_axis + f)` on every face that is not
//! fixed. The accumulator is cleared afterwards.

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
