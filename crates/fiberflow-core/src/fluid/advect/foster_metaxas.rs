//! Explicit finite-difference advection, as in Foster & Metaxas (1996), "Realistic animation of
//! liquids", §3: the convective term `(u·∇)u` is differenced on the staggered grid and integrated
//! with forward Euler. We use first-order upwind (donor-cell) differences, which keep the original
//! method's explicit character and its stability limit `dt·(|u|+|v|+|w|)/dx ≤ 1`; a larger step is
//! refused with an error rather than silently blowing up.

use crate::error::{SimError, SimResult};
use crate::grid::{sample_velocity, FaceMasks, GridDims, MacVelocity};
use rayon::prelude::*;

/// The largest stable time step (s) for the current velocity.
pub fn cfl_limit(vel: &MacVelocity) -> f32 {
    let m: f32 = (0..3)
        .map(|a| {
            vel.c[a]
                .par_iter()
                .fold(|| 0.0f32, |m, &x| m.max(x.abs()))
                .reduce(|| 0.0, f32::max)
        })
        .sum();
    if m > 0.0 {
        vel.dims.dx / m
    } else {
        f32::INFINITY
    }
}

#[inline]
fn neighbor(dims: &GridDims, axis: usize, idx: [usize; 3], b: usize, up: bool, periodic: [bool; 3]) -> Option<usize> {
    let s = dims.face_shape(axis);
    let mut q = idx;
    // On a periodic axis the duplicate face n is face 0: wrap over n (not n+1) positions there.
    let len = if periodic[b] { dims.n[b] } else { s[b] };
    if up {
        if q[b] + 1 < len {
            q[b] += 1;
        } else if periodic[b] {
            q[b] = (q[b] + 1) % len;
        } else {
            return None;
        }
    } else if q[b] > 0 {
        q[b] -= 1;
    } else if periodic[b] {
        q[b] = len - 1;
    } else {
        return None;
    }
    Some(dims.face(axis, q[0], q[1], q[2]))
}

/// `out = src − dt·(src·∇)src` with upwind differences; errors above the CFL limit.
pub fn advect(
    src: &MacVelocity,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
) -> SimResult<()> {
    let limit = cfl_limit(src);
    if dt > limit {
        return Err(SimError::UnstableTimeStep(format!(
            "foster-metaxas advection: dt = {dt:.4e} s exceeds its CFL limit {limit:.4e} s (dx/(|u|+|v|+|w|)); \
             lower dt, enable CFL substepping, or choose semi-lagrangian advection"
        )));
    }
    let dims = src.dims;
    let inv = 1.0 / dims.dx;
    for axis in 0..3 {
        let s = dims.face_shape(axis);
        let q = &src.c[axis];
        let fixed = &masks.fixed[axis];
        out.c[axis].par_chunks_mut(s[0]).enumerate().for_each(|(row, o)| {
            let j = row % s[1];
            let k = row / s[1];
            let base = row * s[0];
            for (i, oi) in o.iter_mut().enumerate() {
                let f = base + i;
                if fixed[f] != 0 {
                    *oi = q[f];
                    continue;
                }
                let mut uvw = sample_velocity(src, dims.face_pos(axis, i, j, k), periodic);
                uvw[axis] = q[f];
                let mut conv = 0.0f32;
                for b in 0..3 {
                    let ub = uvw[b];
                    let grad = if ub > 0.0 {
                        neighbor(&dims, axis, [i, j, k], b, false, periodic).map_or(0.0, |n| (q[f] - q[n]) * inv)
                    } else {
                        neighbor(&dims, axis, [i, j, k], b, true, periodic).map_or(0.0, |n| (q[n] - q[f]) * inv)
                    };
                    conv += ub * grad;
                }
                *oi = q[f] - dt * conv;
            }
        });
    }
    Ok(())
}
