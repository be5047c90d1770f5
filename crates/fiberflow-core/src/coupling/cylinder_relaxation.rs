//! The cylinder law at the undisturbed velocity ([`super::self_induced`]) for a block of one
//! fiber's particles, one stage at a time: first every particle's split of its relative velocity
//! along the tangent and its line factor, then every particle's first sweep (the law and the
//! self-mobility at the interpolated velocity), then every particle's second sweep.
//!
//! Evaluated end to end, one particle's fixed point is a chain of dependent square roots,
//! divisions and logarithms that the processor cannot overlap with the next particle's (the chain
//! is longer than its reorder window); within a stage the particles are independent and their
//! chains run side by side. The arithmetic is that of the per-particle path, bitwise (tested).

use super::cylinder_drag::CylinderLaw;
use super::self_induced::{self, SelfMobility};
use super::{cylinder_split, Kernel};
use crate::fibers::{norm, sub, FiberSet};

/// Particles per block (the stack arrays of one block).
pub(super) const BLOCK: usize = 16;

/// Coefficients `(c∥, c⊥)` (kg/s) and unit tangents, into `out`, of the particles
/// `first..first + w.len()` (global indices, at most [`BLOCK`]) of fiber `f` (at least two
/// particles) with relative velocities `w` (m/s) and load terms `mob` (per particle
/// `[M, S_x, S_y, S_z, s_x, s_y, s_z]`: the fluid mobility factor, the load overlaps and the own
/// overlaps per component, [`super::shared_relaxation::Loaded`]), under the fiber's cylinder
/// `law` and self-`mobility`, for `kernel`.
/// Kept out of line: inlined, it would change how the other laws' per-particle path compiles.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(super) fn block_coefficients(
    fib: &FiberSet,
    f: usize,
    first: usize,
    w: &[[f32; 3]],
    mob: &[[f32; 7]],
    kernel: Kernel,
    law: &CylinderLaw,
    mobility: &SelfMobility,
    out: &mut [((f32, f32), [f32; 3])],
) {
    let n = w.len();
    let mut speeds = [(0.0f32, 0.0f32); BLOCK];
    let mut load = [0.0f32; BLOCK];
    let mut share = [0.0f32; BLOCK];
    for i in 0..n {
        let p = first + i;
        let (a, b) = fib.neighbours(f, p);
        let d = sub(fib.pos[b], fib.pos[a]);
        let (t, wt, wn) = cylinder_split(d, norm(d), w[i]);
        out[i].1 = t;
        speeds[i] = (wt, wn);
        share[i] = fib.length_share(f, p);
        let m = &mob[i];
        let line = self_induced::line_factor_along(w[i], [m[1], m[2], m[3]], [m[4], m[5], m[6]], kernel);
        load[i] = line * share[i];
    }
    let mut c0 = [(0.0f32, 0.0f32); BLOCK];
    let mut a1 = [(0.0f32, 0.0f32); BLOCK];
    for i in 0..n {
        let (wt, wn) = speeds[i];
        c0[i] = law.secant(wt, wn);
        a1[i] = self_induced::first_sweep(c0[i], mobility.at(load[i], (wt * wt + wn * wn).sqrt()));
    }
    for i in 0..n {
        let (wt, wn) = speeds[i];
        let (ut, un) = (wt * a1[i].0, wn * a1[i].1);
        let c1 = law.secant(ut, un);
        let k1 = mobility.at(load[i], (ut * ut + un * un).sqrt());
        let c = self_induced::second_sweep(c0[i], c1, a1[i], k1);
        out[i].0 = (c.0 * share[i], c.1 * share[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::cylinder_drag::CylinderOverrides;
    use crate::coupling::particle_drag;
    use crate::fibers::{DragLaw, FiberMaterial};

    /// The staged block gives bitwise the coefficients and tangents of the per-particle path, for
    /// relative velocities from creeping to Re_d ~ 10³, yawed and along the fiber, with and
    /// without a partial last block.
    #[test]
    fn staged_block_is_bitwise_the_per_particle_coefficients() {
        let mat = FiberMaterial {
            radius: 5e-4,
            drag: DragLaw::Cylinder {
                normal_cd: None,
                tangential_cd: None,
            },
            ..Default::default()
        };
        let mut fib = FiberSet::default();
        let pts: Vec<[f32; 3]> = (0..21)
            .map(|i| {
                let s = i as f32 * 0.004;
                [0.1 + s, 0.1 + 0.3 * s * s, 0.05 + 0.2 * s]
            })
            .collect();
        fib.add_fiber(&pts, mat).unwrap();
        let (rho, nu, dx) = (1000.0f32, 1e-6f32, 0.005f32);
        let len = fib.rest_fiber_length(0);
        let law = CylinderLaw::new(rho, nu, 5e-4, len, CylinderOverrides::default());
        let mobility = SelfMobility::new(rho, nu, dx, len);
        let n = fib.particle_count();
        let w: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                let a = 10f32.powf(-5.0 + 4.0 * i as f32 / n as f32);
                [a * (0.3 + (i % 3) as f32), -0.5 * a, a * (i % 2) as f32]
            })
            .collect();
        let mob: Vec<[f32; 7]> = (0..n)
            .map(|i| {
                let s = 0.3 + 0.05 * (i % 4) as f32;
                [0.4, 2.0 * s, 1.5 * s, 1.8 * s, s, 0.9 * s, 1.1 * s]
            })
            .collect();
        let mut got = vec![((0.0f32, 0.0f32), [0.0f32; 3]); n];
        for first in (0..n).step_by(BLOCK) {
            let end = n.min(first + BLOCK);
            let out = &mut got[first..end];
            block_coefficients(
                &fib,
                0,
                first,
                &w[first..end],
                &mob[first..end],
                Kernel::Trilinear,
                &law,
                &mobility,
                out,
            );
        }
        for p in 0..n {
            let m = &mob[p];
            let line = self_induced::line_factor_along(w[p], [m[1], m[2], m[3]], [m[4], m[5], m[6]], Kernel::Trilinear);
            let (cp, cn, t) = particle_drag(&fib, 0, p, rho, nu, len, w[p], Some((line, &mobility)), Some(&law));
            assert_eq!(got[p], ((cp, cn), t), "particle {p}");
            assert!(cn > 0.0 && cp > 0.0);
        }
    }
}
