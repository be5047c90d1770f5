//! Contact impulses through the implicit fiber solve.
//!
//! The projection ([`super::response`]) finds the contact impulses `J` (per particle) that remove
//! the overlaps and the sliding friction forbids. Applied with the particles' masses alone
//! (`Δx = dt·J/m`, the projection response) they displace contact particles without their
//! neighbours, which in a stiff fiber (ω·dt ≫ 1) stores elastic energy that returns as motion.
//! Here `J` is passed through the implicit step's matrix `A = M + dt·C + dt²·H`
//! ([`crate::fibers::integrate`], linearized at the positions after the integration): the velocity
//! change is `Δv = A⁻¹ J` and the position change `dt·Δv`, what backward Euler produces with the
//! contact impulse in its right-hand side. Prescribed particles are held
//! (their rows eliminated with `Δv = 0`). Since `C` and `H` have zero row sums, `1ᵀ A = 1ᵀ M`: the
//! fiber's momentum changes by `Σ J` exactly, so equal and opposite contact impulses still
//! conserve the total momentum.
//!
//! A stiff fiber shares an impulse with its neighbours, so a contact point moves less than it
//! would with the particle's own mass (`A ≥ M` gives `(A⁻¹)ᵢᵢ ≤ 1/mᵢ`). The projection therefore
//! sizes each impulse with the diagonal 3×3 blocks of `A⁻¹` (the band of the inverse from
//! Takahashi's recursion on the Cholesky factor, [`crate::fibers::banded::Banded::inverse_band`]):
//! with the blocks coupling neighbours, the compliance of a point `g_a x_a + g_b x_b` along `n`,
//! `g_a² w_aa + 2 g_a g_b w_ab + g_b² w_bb` (`w = nᵀ (A⁻¹) n`), is exact, so a single contact is
//! resolved in one pass. The coupling between different contacts through the fiber is not:
//! further passes of detection, projection and response ([`super::ContactParams::passes`], same
//! factors) take up what is left, each group of fibers joined by contacts scaled so that no
//! contact overshoots (many contacts along a stiff fiber move it as a whole, further than each
//! alone would). Contacts with walls and obstacles, which load many particles of a fiber at once
//! (a fiber lying on the floor), use the particles' masses instead, and a last pass projects the
//! remaining overlap, with the masses on fibers soft in bending and through this response, on
//! positions alone, on stiff ones (see [`super`]).

use crate::fibers::banded::Banded;
use crate::fibers::integrate::assemble;
use crate::fibers::{split_by_offsets, FiberSet, FiberWorkspace};
use rayon::prelude::*;

/// The implicit response's per-fiber factors; scratch, never serialized.
#[derive(Clone, Debug, Default)]
pub struct ImplicitWorkspace {
    /// Per fiber, the factored matrix `A` (order 0 when the fiber has no contact candidate or its
    /// matrix did not factor: its response is then `imp/m`).
    factors: Vec<Banded>,
}

/// Per fiber, factor `A` when `active[f]` and write each particle's compliance block `C` (the
/// 3×3 diagonal block of `A⁻¹`, as `[xx, yy, zz, xy, xz, yz]`) into `comp` and the block coupling
/// it to the next particle (`(A⁻¹)_{i,i+1}`, row-major) into `next`; elsewhere, and for particles
/// with `inv_mass == 0`, `C = inv_mass·I` and no coupling. Parallel over independent fibers.
pub(crate) fn prepare(
    fibers: &FiberSet,
    fws: &FiberWorkspace,
    penalty_stiffness: f32,
    dt: f32,
    inv_mass: &[f32],
    active: &[bool],
    ws: &mut ImplicitWorkspace,
    comp: &mut [[f32; 6]],
    next: &mut [[f32; 9]],
) {
    ws.factors.resize_with(fibers.fiber_count(), Banded::default);
    let mut parts = split_by_offsets(comp, &fibers.offsets);
    let mut nexts = split_by_offsets(next, &fibers.offsets);
    parts
        .par_iter_mut()
        .zip(nexts.par_iter_mut())
        .zip(ws.factors.par_iter_mut())
        .enumerate()
        .for_each_init(Vec::new, |z, (f, ((c, cn), m))| {
            let r = fibers.fiber_range(f);
            let w = &inv_mass[r.clone()];
            for (ci, &wi) in c.iter_mut().zip(w) {
                *ci = [wi, wi, wi, 0.0, 0.0, 0.0];
            }
            cn.fill([0.0; 9]);
            m.reset(0);
            // A ring's seam couples its ends outside the band: its contacts use the masses.
            if !active[f] || r.len() < 2 || fibers.is_closed(f) {
                return;
            }
            // The contact impulses act on the fiber's own mass: no added mass here.
            assemble(fibers, fws, f, &fibers.pos[r.clone()], penalty_stiffness, 0.0, dt, m);
            let mut rhs = vec![0.0; 3 * r.len()];
            for (i, &wi) in w.iter().enumerate() {
                if wi == 0.0 {
                    for a in 0..3 {
                        m.eliminate(3 * i + a, 0.0, &mut rhs);
                    }
                }
            }
            if !m.factor() {
                m.reset(0);
                return;
            }
            m.inverse_band(z);
            const W: usize = crate::fibers::banded::B + 1;
            for (i, ci) in c.iter_mut().enumerate() {
                if w[i] == 0.0 {
                    continue;
                }
                let at = |p: usize, q: usize| z[(3 * i + p) * W + (p - q)] as f32;
                *ci = [at(0, 0), at(1, 1), at(2, 2), at(1, 0), at(2, 0), at(2, 1)];
                if i + 1 < w.len() && w[i + 1] != 0.0 {
                    // Block (i, i+1): row dof p of particle i, column dof q of particle i+1.
                    cn[i] = std::array::from_fn(|k| {
                        let (p, q) = (k / 3, k % 3);
                        z[(3 * i + 3 + q) * W + (3 + q - p)] as f32
                    });
                }
            }
        });
}

/// The displacement `A⁻¹ imp` of each fiber with a factor in `ws` (its held particles fixed) and,
/// when `through` is given, `through[f]`; `imp/m` elsewhere and when `ws` is `None`, into `delta`;
/// `imp` is the contact impulse × dt (kg·m).
pub(crate) fn respond(
    fibers: &FiberSet,
    ws: Option<&ImplicitWorkspace>,
    through: Option<&[bool]>,
    inv_mass: &[f32],
    imp: &[[f32; 3]],
    delta: &mut [[f32; 3]],
) {
    let mut parts = split_by_offsets(delta, &fibers.offsets);
    parts
        .par_iter_mut()
        .enumerate()
        .for_each_init(Vec::new, |rhs: &mut Vec<f64>, (f, d)| {
            let r = fibers.fiber_range(f);
            let (j, w) = (&imp[r.clone()], &inv_mass[r.clone()]);
            let m = ws
                .filter(|_| through.is_none_or(|t| t[f]))
                .and_then(|ws| ws.factors.get(f))
                .filter(|m| m.n == 3 * r.len());
            let Some(m) = m else {
                for ((di, ji), &wi) in d.iter_mut().zip(j).zip(w) {
                    *di = ji.map(|x| x * wi);
                }
                return;
            };
            if j.iter().all(|x| *x == [0.0; 3]) {
                d.fill([0.0; 3]);
                return;
            }
            rhs.clear();
            for (ji, &wi) in j.iter().zip(w) {
                let held = wi == 0.0;
                rhs.extend(ji.iter().map(|&x| if held { 0.0 } else { x as f64 }));
            }
            m.solve(rhs);
            for (i, di) in d.iter_mut().enumerate() {
                *di = [0, 1, 2].map(|a| rhs[3 * i + a] as f32);
            }
        });
}
