//! Error-corrected semi-Lagrangian advection.
//!
//! MacCormack (Selle, Fedkiw, Kim, Liu & Rossignac 2008, eq. 5–7): `φ̂ = A(φ)`, `φ̃ = A⁻¹(φ̂)`
//! (the same step traced forward), `φⁿ⁺¹ = φ̂ + ½(φ − φ̃)`. BFECC (Kim, Liu, Llamas & Rossignac
//! 2005): `φ̄ = φ + ½(φ − A⁻¹(A(φ)))`, `φⁿ⁺¹ = A(φ̄)`. Both are second order in smooth flow.
//! Limiter (Selle et al. §4): the result is clamped to the range of the eight old values around
//! the backtraced point, which prevents new extrema and keeps the scheme stable.

use super::semi_lagrangian::{advect_field, backtrace};
use crate::grid::{trilinear_stencil, FaceMasks, MacVelocity, VelocitySampler};
use rayon::prelude::*;

/// MacCormack step: `out` gets the corrected, clamped advection of `src` by itself.
pub fn maccormack(
    src: &MacVelocity,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    fwd: &mut MacVelocity,
    back: &mut MacVelocity,
) {
    advect_field(src, src, fwd, masks, periodic, dt);
    advect_field(src, fwd, back, masks, periodic, -dt);
    correct_and_clamp(src, src, fwd, back, out, masks, periodic, dt, CorrectMode::MacCormack);
}

/// BFECC step: `out` gets the corrected, clamped advection of `src` by itself.
pub fn bfecc(
    src: &MacVelocity,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    t1: &mut MacVelocity,
    t2: &mut MacVelocity,
) {
    advect_field(src, src, t1, masks, periodic, dt);
    advect_field(src, t1, t2, masks, periodic, -dt);
    // t1 <- φ̄ = φ + ½(φ − φ̃)
    for a in 0..3 {
        t1.c[a]
            .par_iter_mut()
            .zip(src.c[a].par_iter().zip(t2.c[a].par_iter()))
            .for_each(|(o, (p, b))| *o = p + 0.5 * (p - b));
    }
    correct_and_clamp(src, t1, t1, t2, out, masks, periodic, dt, CorrectMode::Bfecc);
}

#[derive(Clone, Copy, PartialEq)]
enum CorrectMode {
    MacCormack,
    Bfecc,
}

#[allow(clippy::too_many_arguments)]
fn correct_and_clamp(
    vel: &MacVelocity,
    phi: &MacVelocity,
    fwd: &MacVelocity,
    back: &MacVelocity,
    out: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    mode: CorrectMode,
) {
    let dims = vel.dims;
    let sampler = VelocitySampler::new(vel, periodic);
    for axis in 0..3 {
        let s = dims.face_shape(axis);
        let fixed = &masks.fixed[axis];
        let old = &vel.c[axis];
        out.c[axis].par_chunks_mut(s[0]).enumerate().for_each(|(row, o)| {
            let j = row % s[1];
            let k = row / s[1];
            let base = row * s[0];
            for (i, oi) in o.iter_mut().enumerate() {
                let f = base + i;
                if fixed[f] != 0 {
                    *oi = old[f];
                    continue;
                }
                let x = dims.face_pos(axis, i, j, k);
                let xb = backtrace(&sampler, x, dt);
                let st = trilinear_stencil(&dims, axis, xb, periodic);
                let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                let mut sl = 0.0f32;
                let q = if mode == CorrectMode::Bfecc { &phi.c[axis] } else { old };
                for &(n, w) in &st {
                    let v = old[n as usize];
                    lo = lo.min(v);
                    hi = hi.max(v);
                    sl += w * q[n as usize];
                }
                let corrected = match mode {
                    CorrectMode::MacCormack => fwd.c[axis][f] + 0.5 * (old[f] - back.c[axis][f]),
                    CorrectMode::Bfecc => sl,
                };
                *oi = if corrected < lo || corrected > hi {
                    // Revert to the plain semi-Lagrangian value.
                    match mode {
                        CorrectMode::MacCormack => fwd.c[axis][f],
                        CorrectMode::Bfecc => st.iter().map(|&(n, w)| w * old[n as usize]).sum(),
                    }
                } else {
                    corrected
                };
            }
        });
    }
}
