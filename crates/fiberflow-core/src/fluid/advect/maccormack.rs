//! Error-corrected semi-Lagrangian advection.
//!
//! MacCormack (Selle, Fedkiw, Kim, Liu & Rossignac 2008, eq. 5–7): `φ̂ = A(φ)`, `φ̃ = A⁻¹(φ̂)`
//! (the same step traced forward), `φⁿ⁺¹ = φ̂ + ½(φ − φ̃)`. BFECC (Kim, Liu, Llamas & Rossignac
//! 2005): `φ̄ = φ + ½(φ − A⁻¹(A(φ)))`, `φⁿ⁺¹ = A(φ̄)`. Both are second order in smooth flow.
//! Limiter (Selle et al. §4): the result is clamped to the range of the eight old values around
//! the backtraced point, which prevents new extrema and keeps the scheme stable.

use super::semi_lagrangian::{advect_field, backtrace};
use crate::grid::interp::stencil_bounds_and_sums;
use crate::grid::{trilinear_stencil, FaceMasks, MacVelocity, VelocitySampler};
use rayon::prelude::*;

/// MacCormack step: `phi` advected through `vel`, corrected and clamped, ends in `back` (`fwd`
/// and `back` are scratch).
pub fn maccormack(
    vel: &MacVelocity,
    phi: &MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    fwd: &mut MacVelocity,
    back: &mut MacVelocity,
) {
    advect_field(vel, phi, fwd, masks, periodic, dt);
    advect_field(vel, fwd, back, masks, periodic, -dt);
    correct_and_clamp(vel, phi, phi, fwd, back, masks, periodic, dt, CorrectMode::MacCormack);
}

/// BFECC step: `phi` advected through `vel`, corrected and clamped, ends in `t2` (`t1` and `t2`
/// are scratch).
pub fn bfecc(
    vel: &MacVelocity,
    phi: &MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    t1: &mut MacVelocity,
    t2: &mut MacVelocity,
) {
    advect_field(vel, phi, t1, masks, periodic, dt);
    advect_field(vel, t1, t2, masks, periodic, -dt);
    // t1 <- φ̄ = φ + ½(φ − φ̃)
    for a in 0..3 {
        t1.c[a]
            .par_iter_mut()
            .zip(phi.c[a].par_iter().zip(t2.c[a].par_iter()))
            .for_each(|(o, (p, b))| *o = p + 0.5 * (p - b));
    }
    correct_and_clamp(vel, phi, t1, t1, t2, masks, periodic, dt, CorrectMode::Bfecc);
}

#[derive(Clone, Copy, PartialEq)]
enum CorrectMode {
    MacCormack,
    Bfecc,
}

/// The corrected, clamped value at every face, written over `back` (each face reads only its
/// own `back` value, so in place). `vel` traces the characteristics, `old` is the advected field
/// (its stencil values bound the result), `phi` the field the BFECC's last advection samples.
#[allow(clippy::too_many_arguments)]
fn correct_and_clamp(
    vel: &MacVelocity,
    old_field: &MacVelocity,
    phi: &MacVelocity,
    fwd: &MacVelocity,
    back: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    mode: CorrectMode,
) {
    let dims = vel.dims;
    let sampler = VelocitySampler::new(vel, periodic);
    let old_sampler = VelocitySampler::new(old_field, periodic);
    let bfecc = mode == CorrectMode::Bfecc;
    for axis in 0..3 {
        let s = dims.face_shape(axis);
        let fixed = &masks.fixed[axis];
        let old = &old_field.c[axis];
        // BFECC samples φ̄ with the stencil whose old values bound the result; MacCormack the
        // old field itself.
        let q = if bfecc { &phi.c[axis] } else { old };
        let fwd = &fwd.c[axis];
        back.c[axis]
            .par_chunks_mut(s[0])
            .enumerate()
            .for_each_init(Vec::new, |st8, (row, o)| {
                let j = row % s[1];
                let k = row / s[1];
                let base = row * s[0];
                // `[min, max, Σ w·q, Σ w·old]` of the departure stencils, eight faces at a time
                // where the CPU allows, then one by one.
                let n8 = o.len() / 8 * 8;
                st8.resize(n8, [0.0f32; 4]);
                let first = if sampler.departure_stencils_row8(&old_sampler, q, axis, j, k, dt, st8) {
                    n8
                } else {
                    0
                };
                for (i, oi) in o.iter_mut().enumerate() {
                    let f = base + i;
                    if fixed[f] != 0 {
                        *oi = old[f];
                        continue;
                    }
                    let [lo, hi, sl, sum_old] = if i < first {
                        st8[i]
                    } else {
                        let xb = backtrace(&sampler, dims.face_pos(axis, i, j, k), dt);
                        stencil_bounds_and_sums(&trilinear_stencil(&dims, axis, xb, periodic), old, q)
                    };
                    let corrected = if bfecc { sl } else { fwd[f] + 0.5 * (old[f] - *oi) };
                    *oi = if corrected < lo || corrected > hi {
                        // Revert to the plain semi-Lagrangian value.
                        if bfecc {
                            sum_old
                        } else {
                            fwd[f]
                        }
                    } else {
                        corrected
                    };
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridDims;

    /// The eight-lane departure stencils (backtrace, bounds and both weighted sums) against the
    /// one-face path, bitwise, on a swirl that carries departure points across cells, onto the
    /// clamped walls and across the periodic seams (by a few cells, and by more than a period at
    /// the long step), with signed zeros and a NaN in the fields, for every combination of
    /// periodic axes.
    #[test]
    fn eight_departure_stencils_at_once_equal_the_one_face_ones_bitwise() {
        let dims = GridDims::new(17, 12, 9, 0.05);
        let mut v = MacVelocity::zeros(dims);
        v.fill_with(|a, p| 3.0 * (7.0 * p[(a + 1) % 3] + a as f32).sin() * (3.0 * p[(a + 2) % 3]).cos());
        let mut old = MacVelocity::zeros(dims);
        old.fill_with(|a, p| {
            if p[2] > 0.3 {
                -0.0
            } else {
                (9.0 * p[0]).cos() * p[1] + a as f32
            }
        });
        let mut phi = MacVelocity::zeros(dims);
        phi.fill_with(|a, p| {
            if p[1] > 0.4 {
                0.0
            } else {
                p[0] - p[2] * (a as f32 + 1.0)
            }
        });
        old.c[2][dims.face(2, 5, 5, 3)] = f32::NAN;
        let mut st8 = Vec::new();
        for m in 0..8 {
            let periodic = [m & 1 != 0, m & 2 != 0, m & 4 != 0];
            let (sv, so) = (VelocitySampler::new(&v, periodic), VelocitySampler::new(&old, periodic));
            for dt in [0.04f32, -0.04, 0.3] {
                for axis in 0..3 {
                    let s = dims.face_shape(axis);
                    let n8 = s[0] / 8 * 8;
                    st8.resize(n8, [0.0f32; 4]);
                    for k in 0..s[2] {
                        for j in 0..s[1] {
                            if !sv.departure_stencils_row8(&so, &phi.c[axis], axis, j, k, dt, &mut st8) {
                                return;
                            }
                            for (i, got) in st8.iter().enumerate() {
                                let xb = backtrace(&sv, dims.face_pos(axis, i, j, k), dt);
                                let st = trilinear_stencil(&dims, axis, xb, periodic);
                                let want = stencil_bounds_and_sums(&st, &old.c[axis], &phi.c[axis]);
                                let at = format!("{periodic:?} dt {dt} axis {axis} ({i}, {j}, {k})");
                                // The bounds are only compared with: equal values (either zero sign).
                                assert!(got[0] == want[0] && got[1] == want[1], "bounds {at}");
                                assert_eq!(got[2].to_bits(), want[2].to_bits(), "Σ w·phi {at}");
                                assert_eq!(got[3].to_bits(), want[3].to_bits(), "Σ w·old {at}");
                            }
                        }
                    }
                }
            }
        }
    }
}
