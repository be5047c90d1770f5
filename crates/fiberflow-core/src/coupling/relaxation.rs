//! One fiber's drag impulses over a step: the velocities and fluid mobilities its particles see,
//! the law's coefficients (at the undisturbed velocity for the cylinder law), the exact two-body
//! relaxation of [`super`] and, with `ExponentialWithForces`, the fiber's forced equilibrium.

use super::{
    cylinder_drag, cylinder_relaxation, drag_impulse, interpolate_with, particle_drag, self_induced, shared_relaxation,
    CouplingParams, DragIntegration, DragLaw, Kernel,
};
use crate::fibers::added_mass::added_mass_of;
use crate::fibers::{dot, sub, FiberSet};
use crate::grid::peskin_delta::Peskin4Nodes;
use crate::grid::MacVelocity;
use crate::grid::Stencil8;
use cylinder_relaxation::BLOCK;

/// What every fiber's relaxation reads (the coupling stage's inputs).
pub(super) struct FiberStage<'a> {
    pub fib: &'a FiberSet,
    pub vel: &'a MacVelocity,
    /// Every particle's kernel weights summed on the faces (when `shared` or `undisturbed`).
    pub load: &'a [Vec<f32>; 3],
    /// Every particle's trilinear stencils per component (when loaded; empty otherwise).
    pub tri: &'a [Vec<Stencil8>; 3],
    pub constrained: &'a [bool],
    /// The fiber forces of the `fiber_forces` stage (N).
    pub force_on: &'a [[f32; 3]],
    pub params: &'a CouplingParams,
    pub periodic: [bool; 3],
    pub density: f32,
    pub viscosity: f32,
    pub dt: f32,
    /// ρdx³ (kg).
    pub cell_mass: f32,
    pub two_way: bool,
    pub shared: bool,
    pub undisturbed: bool,
}

/// The cylinder law of fiber `f` with its per-fiber constants, if it uses that law.
fn cylinder_law(st: &FiberStage, f: usize, len: f32) -> Option<cylinder_drag::CylinderLaw> {
    let mat = &st.fib.materials[f];
    match mat.drag {
        DragLaw::Cylinder {
            normal_cd,
            tangential_cd,
        } => {
            let over = cylinder_drag::CylinderOverrides {
                normal: normal_cd,
                tangential: tangential_cd,
            };
            Some(cylinder_drag::CylinderLaw::new(
                st.density,
                st.viscosity,
                mat.radius,
                len,
                over,
            ))
        }
        _ => None,
    }
}

/// The fiber's mean acceleration from its non-drag forces (internal ones cancel), along the axis
/// with the fiber's mass and across it with its added mass too (zero unless `ExponentialWithForces`).
fn mean_accelerations(st: &FiberStage, f: usize) -> ([f32; 3], [f32; 3]) {
    if st.params.integration != DragIntegration::ExponentialWithForces {
        return ([0.0; 3], [0.0; 3]);
    }
    let (mut f_sum, mut m_sum, mut ma_sum) = ([0.0f64; 3], 0.0f64, 0.0f64);
    for p in st.fib.fiber_range(f) {
        for a in 0..3 {
            f_sum[a] += st.force_on[p][a] as f64;
        }
        m_sum += st.fib.mass[p] as f64;
        ma_sum += added_mass_of(st.fib, f, p, st.density) as f64;
    }
    (
        f_sum.map(|x| (x / m_sum) as f32),
        f_sum.map(|x| (x / (m_sum + ma_sum)) as f32),
    )
}

/// `(c dt − g)·w∞` along each principal direction, with `g = (1 − e^(−c s dt))/s` and
/// `w∞ = −ā/(c s_body)`: the part of the impulse that relaxes toward the forced equilibrium
/// (`ExponentialWithForces`). `s_body` is the particle's own `1/m` (with the added mass across the
/// axis), not the pair's `s = 1/m + 1/M`: in the fluid the particle's parcel is held by pressure
/// and viscosity, so at a steady state the drag carries the whole weight, `c w∞ = −m ā`, where the
/// isolated pair `m`, `M` would accelerate together and leave the drag a fraction `1/(m s)` of it.
fn toward_forced_equilibrium(
    c: (f32, f32),
    s: (f32, f32),
    s_body: (f32, f32),
    t: [f32; 3],
    accel: ([f32; 3], [f32; 3]),
    dt: f32,
) -> [f32; 3] {
    let at = dot(accel.0, t);
    let a_par = [at * t[0], at * t[1], at * t[2]];
    let atp = dot(accel.1, t);
    let a_perp = sub(accel.1, [atp * t[0], atp * t[1], atp * t[2]]);
    let k = |c: f32, s: f32, s_body: f32| {
        if c * s > 0.0 && s_body > 0.0 {
            let g = -(-c * s * dt).exp_m1() / s;
            -(c * dt - g) / (c * s_body)
        } else {
            0.0
        }
    };
    let (k_par, k_perp) = (k(c.0, s.0, s_body.0), k(c.1, s.1, s_body.1));
    [0, 1, 2].map(|a| k_par * a_par[a] + k_perp * a_perp[a])
}

/// Fill `out` with the drag impulses (N·s) of fiber `f`'s particles; `nd` receives their Peskin
/// factors (when the fiber uses that kernel and they were not computed before); `mob` (sized to
/// the fiber when loaded) holds each particle's fluid mobility terms between the two passes.
pub(super) fn fiber_impulses(
    st: &FiberStage,
    f: usize,
    out: &mut [[f32; 3]],
    nd: &mut [Option<Peskin4Nodes>],
    mob: &mut [[f32; 7]],
) {
    let (fib, vel, periodic, dt) = (st.fib, st.vel, st.periodic, st.dt);
    let (density, viscosity, cell_mass) = (st.density, st.viscosity, st.cell_mass);
    let (shared, constrained) = (st.shared, st.constrained);
    let r = fib.fiber_range(f);
    let kernel = fib.materials[f].kernel;
    let len = fib.rest_fiber_length(f);
    let cylinder = cylinder_law(st, f, len);
    // Shared fluid mass or the undisturbed velocity: every particle's velocity and load overlap
    // first; shared, the relaxation with the fiber's largest `s` (see [`shared_relaxation`]).
    let mut s_fiber = 0.0f32;
    let correct = st.undisturbed && cylinder.is_some();
    if shared || correct {
        for (q, (o, p)) in out.iter_mut().zip(r.clone()).enumerate() {
            let node = shared_relaxation::cached_of((&[], st.tri), p);
            let node = (nd.get(q).and_then(Option::as_ref), node.1);
            let ld = shared_relaxation::interpolate_loaded(vel, st.load, kernel, fib.pos[p], periodic, node);
            let (share, w2) = (ld.share, ld.w2);
            *o = ld.u;
            let inv_m = if constrained[p] { 0.0 } else { 1.0 / fib.mass[p] };
            let m2 = if shared {
                share[0].max(share[1]).max(share[2])
            } else {
                w2
            };
            s_fiber = s_fiber.max(inv_m + m2 / cell_mass);
            let o = ld.own;
            mob[q] = [m2, share[0], share[1], share[2], o[0], o[1], o[2]];
        }
    }
    let accel = mean_accelerations(st, f);
    let inv_s_fiber = (s_fiber > 0.0).then(|| 1.0 / s_fiber);
    let self_mob = self_induced::SelfMobility::new(density, viscosity, vel.dims.dx, len);
    // The impulse of particle `p` from its relative velocity `w`, fluid mobility factor `w2`,
    // coefficients `c` and tangent `t`.
    let forced = st.params.integration == DragIntegration::ExponentialWithForces;
    let inv_s = inv_s_fiber.filter(|_| shared);
    let impulse = |p: usize, w: [f32; 3], w2: f32, c: (f32, f32), t: [f32; 3]| {
        // The particle's own inverse masses (across the axis with its added mass): in the
        // relaxation unless the fluid mass is shared, and in the forced equilibrium.
        let (inv_m, inv_m_perp) = if constrained[p] || (shared && !forced) {
            (0.0, 0.0)
        } else {
            let m_a = added_mass_of(fib, f, p, density);
            (1.0 / fib.mass[p], 1.0 / (fib.mass[p] + m_a))
        };
        let inv_big_m = if st.two_way { w2 / cell_mass } else { 0.0 };
        let s = if shared {
            (s_fiber, s_fiber)
        } else {
            (inv_m + inv_big_m, inv_m_perp + inv_big_m)
        };
        let mut o = drag_impulse(c, t, w, s, inv_s, st.params.integration, dt);
        if forced && inv_m > 0.0 {
            let extra = toward_forced_equilibrium(c, s, (inv_m, inv_m_perp), t, accel, dt);
            for a in 0..3 {
                o[a] += extra[a];
            }
        }
        o
    };
    if let (true, Some(law), 2..) = (correct, cylinder.as_ref(), r.len()) {
        // The cylinder law with the correction: a block of particles at a time, stage by stage.
        let mut block = [((0.0f32, 0.0f32), [0.0f32; 3]); BLOCK];
        for (b, (chunk, mob)) in out.chunks_mut(BLOCK).zip(mob.chunks(BLOCK)).enumerate() {
            let (first, n) = (r.start + b * BLOCK, chunk.len());
            let mut w = [[0.0f32; 3]; BLOCK];
            for i in 0..n {
                w[i] = sub(chunk[i], fib.vel[first + i]);
            }
            let coefficients = &mut block[..n];
            cylinder_relaxation::block_coefficients(fib, f, first, &w[..n], mob, kernel, law, &self_mob, coefficients);
            for i in 0..n {
                let (c, t) = block[i];
                chunk[i] = impulse(first + i, w[i], mob[i][0], c, t);
            }
        }
        return;
    }
    for (q, (o, p)) in out.iter_mut().zip(r).enumerate() {
        let (u, w2) = if shared || correct {
            (*o, mob[q][0])
        } else {
            let node = (kernel == Kernel::Peskin4).then(|| Peskin4Nodes::new(&vel.dims, fib.pos[p], periodic));
            if let Some(slot) = nd.get_mut(q) {
                *slot = node;
            }
            interpolate_with(vel, kernel, fib.pos[p], periodic, node.as_ref(), None)
        };
        let w = sub(u, fib.vel[p]);
        let (c_par, c_perp, t) = particle_drag(fib, f, p, density, viscosity, len, w, None, cylinder.as_ref());
        *o = impulse(p, w, w2, (c_par, c_perp), t);
    }
}
