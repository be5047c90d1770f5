//! Semi-Lagrangian advection (Stam 1999): the new value at a face is the old field sampled at the
//! point that the flow carries onto the face in `dt`, found by an RK2 (midpoint) backtrace
//! `x* = x − dt·u(x − ½dt·u(x))`. Trilinear sampling never creates new extrema, so the scheme is
//! stable at any time step; its error is first order with numerical diffusion ∝ dx.

use crate::grid::interp::{FaceRow, Interp};
use crate::grid::{face_velocity_row, sample_cubic, FaceMasks, MacVelocity, VelocitySampler};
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
    step_back(x, vel.sample(midpoint(x, u1, dt)), dt)
}

/// The RK2 midpoint `x − ½dt·u1`.
#[inline(always)]
fn midpoint(x: [f32; 3], u1: [f32; 3], dt: f32) -> [f32; 3] {
    [
        x[0] - 0.5 * dt * u1[0],
        x[1] - 0.5 * dt * u1[1],
        x[2] - 0.5 * dt * u1[2],
    ]
}

/// The departure point `x − dt·u2`.
#[inline(always)]
fn step_back(x: [f32; 3], u2: [f32; 3], dt: f32) -> [f32; 3] {
    [x[0] - dt * u2[0], x[1] - dt * u2[1], x[2] - dt * u2[2]]
}

/// `out = q` advected through `vel` over `dt` with trilinear sampling. Fixed faces copy `q`
/// unchanged.
pub fn advect_field(
    vel: &MacVelocity,
    q: &MacVelocity,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
) {
    advect_field_then(vel, q, out, masks, periodic, dt, Interp::Trilinear, None);
}

/// `out = q` advected through `vel` over `dt`, row by row, `q` sampled at the departure points
/// with `interp`, then `post` on each row of `out` as soon as it is written. Fixed faces copy `q`
/// unchanged. Eight faces at a time where the CPU and the grid allow
/// ([`VelocitySampler::backtrace_row8`], bitwise the one-face values), the rest one by one.
#[allow(clippy::too_many_arguments)]
pub fn advect_field_then(
    vel: &MacVelocity,
    q: &MacVelocity,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    interp: Interp,
    post: Option<&super::RowHook<'_>>,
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
            .for_each_init(Vec::new, |u1, (r, o)| {
                let (j, k, base) = (r % s[1], r / s[1], r * s[0]);
                face_velocity_row(vel, axis, j, k, periodic, u1);
                let row = FaceRow {
                    axis,
                    j,
                    k,
                    u1,
                    qa: &qa[base..],
                    fixed: &fixed[base..],
                };
                let n8 = o.len() / 8 * 8;
                let first = if sampler.backtrace_row8(&q_sampler, &row, dt, interp, &mut o[..n8]) {
                    n8
                } else {
                    0
                };
                for i in first..o.len() {
                    o[i] = if fixed[base + i] != 0 {
                        qa[base + i]
                    } else {
                        let xb = backtrace_from(&sampler, dims.face_pos(axis, i, j, k), u1[i], dt);
                        match interp {
                            Interp::Trilinear => q_sampler.component(axis, xb),
                            Interp::CatmullRom => sample_cubic(qa, &dims, axis, xb, periodic),
                        }
                    };
                }
                if let Some(post) = post {
                    post(axis, r, o);
                }
            });
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::grid::{CellFlags, DomainBoundaries, GridDims};

    /// `advect_field_then` of `q` through `v` over `dt` with `interp` against the one-face path
    /// (face-centre velocity, `backtrace_from`, then `component` or `sample_cubic`), face by face
    /// and bitwise, on a closed box.
    pub(crate) fn assert_rows_equal_the_one_face_path(v: &MacVelocity, q: &MacVelocity, dt: f32, interp: Interp) {
        let dims = v.dims;
        let masks = FaceMasks::build(&CellFlags::all_fluid(dims), &DomainBoundaries::closed());
        let mut out = MacVelocity::zeros(dims);
        advect_field_then(v, q, &mut out, &masks, [false; 3], dt, interp, None);
        let (sv, sq) = (VelocitySampler::new(v, [false; 3]), VelocitySampler::new(q, [false; 3]));
        let mut u1 = Vec::new();
        for axis in 0..3 {
            let s = dims.face_shape(axis);
            for k in 0..s[2] {
                for j in 0..s[1] {
                    face_velocity_row(v, axis, j, k, [false; 3], &mut u1);
                    for (i, &u) in u1.iter().enumerate() {
                        let f = dims.face(axis, i, j, k);
                        let want = if masks.fixed[axis][f] != 0 {
                            q.c[axis][f]
                        } else {
                            let xb = backtrace_from(&sv, dims.face_pos(axis, i, j, k), u, dt);
                            match interp {
                                Interp::Trilinear => sq.component(axis, xb),
                                Interp::CatmullRom => sample_cubic(&q.c[axis], &dims, axis, xb, [false; 3]),
                            }
                        };
                        assert_eq!(
                            out.c[axis][f].to_bits(),
                            want.to_bits(),
                            "{interp:?}, dt {dt}, axis {axis} face ({i}, {j}, {k})"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn eight_faces_at_once_equal_the_one_face_backtrace_bitwise() {
        // Rows of 17/16/16 faces (u/v/w): the batches of eight and a remainder; a strong swirl so
        // the backtraces cross cells and reach the clamped border.
        let dims = GridDims::new(16, 13, 11, 0.05);
        let mut v = MacVelocity::zeros(dims);
        v.fill_with(|a, p| 2.0 * (7.0 * p[(a + 1) % 3] + a as f32).sin() * (3.0 * p[(a + 2) % 3]).cos());
        let mut q = MacVelocity::zeros(dims);
        q.fill_with(|a, p| p[0] * p[1] - p[2] + a as f32);
        assert_rows_equal_the_one_face_path(&v, &q, 0.04, Interp::Trilinear);
    }
}
