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

/// Where a fiber's factor stands in the current step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Factor {
    /// No factor: the fiber responds with its particles' masses (no contact candidate, a ring, or
    /// kept to its masses for the last pass).
    #[default]
    Masses,
    /// It has a contact candidate and is factored when a contact first needs it.
    Pending,
    /// Factored (or its matrix did not factor: then its factor has order 0).
    Ready,
}

/// The implicit response's per-fiber factors; scratch, never serialized.
#[derive(Clone, Debug, Default)]
pub struct ImplicitWorkspace {
    /// Per fiber, the factored matrix `A` (order 0 when the fiber has no contact candidate, is
    /// not factored yet or its matrix did not factor: its response is then `imp/m`).
    factors: Vec<Banded>,
    state: Vec<Factor>,
    /// The positions the matrices are linearized at: the integrator's result, before any pass.
    pos: Vec<[f32; 3]>,
    /// Scratch of the inverse band.
    z: Vec<f64>,
}

/// What a fiber's factor depends on besides its positions.
#[derive(Clone, Copy)]
pub(crate) struct Setup<'a> {
    pub fibers: &'a FiberSet,
    pub fws: &'a FiberWorkspace,
    pub penalty_stiffness: f32,
    pub dt: f32,
}

impl ImplicitWorkspace {
    /// Start a step: the fibers with `active[f]` (a contact candidate) are to be factored at the
    /// current positions, when first needed ([`Self::ensure`], [`Self::ensure_all`]); the others
    /// respond with their masses. A factor depends on the fiber alone, so when it is computed does
    /// not change it: factoring only the fibers that meet a contact gives the response of
    /// factoring all.
    pub(crate) fn begin(&mut self, fibers: &FiberSet, active: &[bool]) {
        let nf = fibers.fiber_count();
        self.factors.resize_with(nf, Banded::default);
        self.factors.iter_mut().for_each(|m| m.reset(0));
        self.state.clear();
        self.state.extend((0..nf).map(|f| {
            // A ring's seam couples its ends outside the band: its contacts use the masses.
            if active[f] && fibers.fiber_range(f).len() >= 2 && !fibers.is_closed(f) {
                Factor::Pending
            } else {
                Factor::Masses
            }
        }));
        self.pos.clear();
        self.pos.extend_from_slice(&fibers.pos);
    }
    /// Keep fiber `f` to its masses from now on, unless it is factored already.
    pub(crate) fn keep_masses(&mut self, f: usize) {
        if self.state[f] == Factor::Pending {
            self.state[f] = Factor::Masses;
        }
    }
    /// Factor fiber `f` if it is pending, writing its compliances into `comp` and `next` (whole
    /// arrays, indexed by particle; see [`factor_fiber`]).
    #[inline]
    pub(crate) fn ensure(
        &mut self,
        s: &Setup,
        inv_mass: &[f32],
        f: usize,
        comp: &mut [[f32; 6]],
        next: &mut [[f32; 9]],
    ) {
        if self.state[f] != Factor::Pending {
            return;
        }
        let r = s.fibers.fiber_range(f);
        let (c, n) = (&mut comp[r.clone()], &mut next[r.clone()]);
        factor_fiber(
            s,
            &inv_mass[r.clone()],
            &self.pos,
            f,
            &mut self.factors[f],
            &mut self.z,
            c,
            n,
        );
        self.state[f] = Factor::Ready;
    }
    /// [`Self::ensure`] for every pending fiber with `want(f)`, in parallel over fibers.
    pub(crate) fn ensure_all(
        &mut self,
        s: &Setup,
        inv_mass: &[f32],
        want: impl Fn(usize) -> bool + Sync,
        comp: &mut [[f32; 6]],
        next: &mut [[f32; 9]],
    ) {
        let offsets = &s.fibers.offsets;
        let mut parts = split_by_offsets(comp, offsets);
        let mut nexts = split_by_offsets(next, offsets);
        let pos = &self.pos;
        parts
            .par_iter_mut()
            .zip(nexts.par_iter_mut())
            .zip(self.factors.par_iter_mut())
            .zip(self.state.par_iter_mut())
            .enumerate()
            .filter(|(f, (_, st))| **st == Factor::Pending && want(*f))
            .for_each_init(Vec::new, |z, (f, (((c, cn), m), st))| {
                factor_fiber(s, &inv_mass[s.fibers.fiber_range(f)], pos, f, m, z, c, cn);
                *st = Factor::Ready;
            });
    }
}

/// Factor `A` of fiber `f` (inverse masses `w`), linearized at `pos`, into `m`, and write each of its particles'
/// compliance block `C` (the 3×3 diagonal block of `A⁻¹`, as `[xx, yy, zz, xy, xz, yz]`) into
/// `c` and the block coupling it to the next particle (`(A⁻¹)_{i,i+1}`, row-major) into `cn`;
/// for particles with `inv_mass == 0`, and for all when `A` does not factor (`m` left of order 0),
/// `C = inv_mass·I` and no coupling.
#[allow(clippy::too_many_arguments)]
fn factor_fiber(
    s: &Setup,
    w: &[f32],
    pos: &[[f32; 3]],
    f: usize,
    m: &mut Banded,
    z: &mut Vec<f64>,
    c: &mut [[f32; 6]],
    cn: &mut [[f32; 9]],
) {
    let fibers = s.fibers;
    let r = fibers.fiber_range(f);
    for (ci, &wi) in c.iter_mut().zip(w) {
        *ci = [wi, wi, wi, 0.0, 0.0, 0.0];
    }
    cn.fill([0.0; 9]);
    // The contact impulses act on the fiber's own mass: no added mass here.
    assemble(fibers, s.fws, f, &pos[r.clone()], s.penalty_stiffness, 0.0, s.dt, m);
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
