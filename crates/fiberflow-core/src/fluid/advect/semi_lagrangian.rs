//! Semi-Lagrangian advection (Stam 1999): the new value at a face is the old field sampled at the
//! point that the flow carries onto the face in `dt`, found by an RK2 (midpoint) backtrace
//! `x* = x − dt·u(x − ½dt·u(x))`. Trilinear sampling never creates new extrema, so the scheme is
//! stable at any time step; its error is first order with numerical diffusion ∝ dx.

use crate::grid::{face_velocity_row, FaceMasks, MacVelocity, VelocitySampler};
use rayon::prelude::*;

/// RK2 backtrace of point `x` through the sampled velocity over `dt` (negative `dt` traces
/// forward).
#[inline]
pub fn backtrace(vel: &VelocitySampler, x: [f32; 3], dt: f32) -> [f32; 3] {
    backtrace_from(vel, x, vel.sample(x), dt)
}

/// [`backtrace`] given the velocity `u1` at `x` (known exactly at a face centre).
#[inline]
pub fn backtrace_from(vel: &VelocitySampler, x: [f32; 3], u1: [f32; 3], dt: f32) -> [f32; 3] {
    let xm = [
        x[0] - 0.5 * dt * u1[0],
        x[1] - 0.5 * dt * u1[1],
        x[2] - 0.5 * dt * u1[2],
    ];
    let u2 = vel.sample(xm);
    [x[0] - dt * u2[0], x[1] - dt * u2[1], x[2] - dt * u2[2]]
}

/// `out = q` advected through `vel` over `dt`. Fixed faces copy `q` unchanged.
pub fn advect_field(
    vel: &MacVelocity,
    q: &MacVelocity,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
) {
    let dims = vel.dims;
    let sampler = VelocitySampler::new(vel, periodic);
    let q_sampler = VelocitySampler::new(q, periodic);
    for axis in 0..3 {
        let s = dims.face_shape(axis);
        let qa = &q.c[axis];
        let fixed = &masks.fixed[axis];
        out.c[axis]
            .par_chunks_mut(s[0])
            .enumerate()
            .for_each_init(Vec::new, |u1, (row, o)| {
                let j = row % s[1];
                let k = row / s[1];
                let base = row * s[0];
                face_velocity_row(vel, axis, j, k, periodic, u1);
                for (i, oi) in o.iter_mut().enumerate() {
                    if fixed[base + i] != 0 {
                        *oi = qa[base + i];
                        continue;
                    }
                    let x = dims.face_pos(axis, i, j, k);
                    let xb = backtrace_from(&sampler, x, u1[i], dt);
                    *oi = q_sampler.component(axis, xb);
                }
            });
    }
}
