//! Strong coupling of free fibers: the forcing's corrections solved together with the fibers'
//! implicit step, so that light fibers (a filament or flag of about the fluid's mass per length)
//! stay stable.
//!
//! With the weak exchange the fiber velocity `V` the fluid is forced to is last step's, and the
//! opposite impulse then moves a fiber by `ρ dx³ q/m` per point: when the fluid the kernels move,
//! `~ρ·dx²` per unit length, outweighs the fiber, the next slip is larger than this one and the
//! exchange diverges (the added-mass instability of partitioned schemes, Causin, Gerbeau & Nobile
//! 2005). Here the point velocities are those of the fiber *after* its step, which is linear in
//! the impulse it receives (the linearized backward Euler of [`crate::fibers::integrate`]):
//! `V⁺ = V_free − R q`, `R = ρ dx³ P K⁻¹ Pᵀ Ω`, with `V_free` the fiber's step without the
//! exchange, `K` its implicit matrix (prescribed particles eliminated: they do not respond), `P`
//! the interpolation from particles to Lagrangian points ([`super::lagrangian`]), `Ω` each
//! point's total kernel weight. No-slip `U + A q = V⁺` becomes
//!
//! `(A + R) q = V_free − U`,
//!
//! the Schur-complement system of a monolithic fluid–structure step in the manner of Goza &
//! Colonius (2017, "A strongly-coupled immersed-boundary formulation for thin elastic
//! structures", *J. Comput. Phys.* 336, eqs. 20–24), with the structure linearized once per
//! step (their first Newton iterate). `A` and `R` are both symmetric positive semi-definite, so
//! the same gain-preconditioned conjugate gradients solve it, the gains now `g_l + (R̃·1)_l` with
//! `R̃` the lumped-mass `ρ dx³ P M⁻¹ Pᵀ Ω`; each application of `R` is one fiber step
//! ([`crate::fibers::integrate::advance`]) on a scratch copy with the trial impulse, the
//! response read off against `V_free`. Nothing else changes: the spreading, and the impulse the
//! fibers receive, are exactly those of [`super::forcing`], so momentum is exchanged as before.
//! The fluid's pressure increment after the forcing is still explicit for the fiber (it feels
//! it through the next step's slip), which is what Goza & Colonius' analysis and the flapping
//! filament find stable.

use super::forcing;
use super::lagrangian::LagrangianPoints;
use crate::fibers::forces::FiberEnvironment;
use crate::fibers::{FiberParams, FiberSet, FiberWorkspace};
use crate::grid::peskin_delta::Peskin4Nodes;
use crate::grid::{FaceMasks, GridDims};
use rayon::prelude::*;

/// The fibers' step as a function of an extra impulse on their particles, for one (sub)step.
pub struct FiberResponse<'a> {
    params: &'a FiberParams,
    env: FiberEnvironment<'a>,
    time: f64,
    dt: f32,
    start: (Vec<[f32; 3]>, Vec<[f32; 3]>),
    base: Vec<[f32; 3]>,
    scratch: FiberSet,
    ws: FiberWorkspace,
    /// Particle velocities (m/s) after the step without the exchange.
    pub free: Vec<[f32; 3]>,
    /// Fiber steps taken so far.
    pub evaluations: usize,
}

impl<'a> FiberResponse<'a> {
    /// The response of `fibers` stepped by `dt` from `time` with the forces and impulses of `ws`;
    /// `None` when no particle is free (nothing responds) or the step fails (the fiber stage will
    /// report it).
    pub fn new(
        fibers: &FiberSet,
        ws: &FiberWorkspace,
        params: &'a FiberParams,
        env: FiberEnvironment<'a>,
        time: f64,
        dt: f32,
    ) -> Option<Self> {
        if !ws.fits(fibers) || ws.constrained.iter().all(|c| *c) {
            return None;
        }
        let scratch_ws = FiberWorkspace {
            force: ws.force.clone(),
            impulse: ws.impulse.clone(),
            constrained: ws.constrained.clone(),
            contact: ws.contact.clone(),
            ..Default::default()
        };
        let mut r = Self {
            params,
            env,
            time,
            dt,
            start: (fibers.pos.clone(), fibers.vel.clone()),
            base: ws.impulse.clone(),
            scratch: fibers.clone(),
            ws: scratch_ws,
            free: Vec::new(),
            evaluations: 0,
        };
        r.free = r.velocities(&vec![[0.0; 3]; fibers.pos.len()])?;
        Some(r)
    }

    /// Particle velocities after the step with `extra` (N·s per particle) added to the impulses.
    fn velocities(&mut self, extra: &[[f32; 3]]) -> Option<Vec<[f32; 3]>> {
        self.scratch.pos.copy_from_slice(&self.start.0);
        self.scratch.vel.copy_from_slice(&self.start.1);
        for ((j, b), e) in self.ws.impulse.iter_mut().zip(&self.base).zip(extra) {
            *j = std::array::from_fn(|a| b[a] + e[a]);
        }
        self.evaluations += 1;
        let (p, env) = (self.params, &self.env);
        crate::fibers::integrate::advance(&mut self.scratch, &mut self.ws, p, env, self.time, self.dt).ok()?;
        Some(self.scratch.vel.clone())
    }
}

/// The velocity at every point of the particle velocities `v` (the interpolation `P`).
pub fn at_points(pts: &LagrangianPoints, v: &[[f32; 3]]) -> Vec<[f32; 3]> {
    pts.carrier
        .iter()
        .map(|c| {
            let (a, b, t) = (v[c.a as usize], v[c.b as usize], c.t);
            std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
        })
        .collect()
}

/// What the strongly coupled solve found.
pub struct Coupled {
    /// The corrections `q` (m/s per point and component).
    pub q: Vec<[f32; 3]>,
    /// The fibers' velocity at the points after their step with the exchange, `V_free − R q`.
    pub target: Vec<[f32; 3]>,
}

/// Solve `(A + R) q = slip` (`slip = V_free − U` at the points) by `iterations` steps of
/// gain-preconditioned conjugate gradients over all points and components together, from `start`
/// (the last step's corrections at the same points) when it leaves the smaller residual.
/// `v_free` are the points' velocities without the exchange, `cell_mass` ρ dx³ (kg); `st` the
/// fluid's stencils and gains ([`forcing::Stencils`]), `load` the zeroed scratch fields.
#[allow(clippy::too_many_arguments)]
pub fn corrections(
    st: &forcing::Stencils,
    slip: &[[f32; 3]],
    v_free: &[[f32; 3]],
    start: Option<&[[f32; 3]]>,
    iterations: usize,
    load: &mut [Vec<f32>; 3],
    pts: &LagrangianPoints,
    cell_mass: f64,
    response: &mut FiberResponse,
) -> Coupled {
    let (nodes, dims, masks, gain) = (st.nodes, st.dims, st.masks, &st.gain);
    let n = nodes.len();
    let weight = total_weights(nodes, dims);
    let inv = preconditioner(gain, &weight, pts, response, cell_mass);
    let mut apply = |p: &[[f32; 3]]| -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        let ap = fluid_apply(nodes, dims, masks, load, p);
        let rp = fiber_apply(pts, response, &weight, cell_mass, p);
        (
            ap.iter()
                .zip(&rp)
                .map(|(a, r)| std::array::from_fn(|k| a[k] + r[k]))
                .collect(),
            rp,
        )
    };
    let dot = |a: &[[f32; 3]], b: &[[f32; 3]]| -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (0..3).map(|k| x[k] as f64 * y[k] as f64).sum::<f64>())
            .sum()
    };
    let precond = |r: &[[f32; 3]]| -> Vec<[f32; 3]> {
        r.iter()
            .zip(&inv)
            .map(|(r, i)| std::array::from_fn(|k| r[k] * i[k]))
            .collect()
    };
    let masked = |v: &[[f32; 3]]| -> Vec<[f32; 3]> {
        v.iter()
            .zip(&inv)
            .map(|(v, i)| std::array::from_fn(|k| if i[k] > 0.0 { v[k] } else { 0.0 }))
            .collect()
    };
    let mut r = masked(slip);
    let mut q = vec![[0.0f32; 3]; n];
    let mut rq = vec![[0.0f32; 3]; n];
    if let Some(q0) = start {
        let q0 = masked(q0);
        let (b0, r0q) = apply(&q0);
        let r0: Vec<[f32; 3]> = r
            .iter()
            .zip(&b0)
            .map(|(r, b)| std::array::from_fn(|k| r[k] - b[k]))
            .collect();
        if dot(&r0, &precond(&r0)) < dot(&r, &precond(&r)) {
            (q, r, rq) = (q0, r0, r0q);
        }
    }
    let mut z = precond(&r);
    let mut d = z.clone();
    let mut rz = dot(&r, &z);
    for _ in 0..iterations {
        if rz <= 0.0 {
            break;
        }
        let (bd, rd) = apply(&d);
        let dbd = dot(&d, &bd);
        if dbd <= 0.0 {
            break;
        }
        let alpha = (rz / dbd) as f32;
        for l in 0..n {
            for k in 0..3 {
                q[l][k] += alpha * d[l][k];
                r[l][k] -= alpha * bd[l][k];
                rq[l][k] += alpha * rd[l][k];
            }
        }
        z = precond(&r);
        let rz_new = dot(&r, &z);
        let beta = (rz_new / rz) as f32;
        rz = rz_new;
        for l in 0..n {
            for k in 0..3 {
                d[l][k] = z[l][k] + beta * d[l][k];
            }
        }
    }
    let target = v_free
        .iter()
        .zip(&rq)
        .map(|(v, r)| std::array::from_fn(|k| v[k] - r[k]))
        .collect();
    Coupled { q, target }
}

/// Per point and component, the total kernel weight `Ω_l` (1 up to round-off inside the domain).
fn total_weights(nodes: &[Peskin4Nodes], dims: &GridDims) -> Vec<[f32; 3]> {
    nodes
        .par_iter()
        .map(|nd| {
            std::array::from_fn(|axis| {
                let mut s = 0.0f32;
                nd.for_each(dims, axis, |_, w| s += w);
                s
            })
        })
        .collect()
}

/// `A p` per component, in parallel over the components.
fn fluid_apply(
    nodes: &[Peskin4Nodes],
    dims: &GridDims,
    masks: &FaceMasks,
    load: &mut [Vec<f32>; 3],
    p: &[[f32; 3]],
) -> Vec<[f32; 3]> {
    let per_axis: Vec<Vec<f32>> = load
        .par_iter_mut()
        .enumerate()
        .map(|(axis, field)| {
            let pa: Vec<f32> = p.iter().map(|v| v[axis]).collect();
            let out = forcing::apply(nodes, dims, axis, &masks.fixed[axis], field, &pa);
            forcing::clear(nodes, dims, axis, field);
            out
        })
        .collect();
    (0..p.len())
        .map(|l| [per_axis[0][l], per_axis[1][l], per_axis[2][l]])
        .collect()
}

/// `R p`: the points' velocity change, with the sign reversed, when the fibers receive the
/// impulse `−ρ dx³ Ω p` at the points.
fn fiber_apply(
    pts: &LagrangianPoints,
    response: &mut FiberResponse,
    weight: &[[f32; 3]],
    cell_mass: f64,
    p: &[[f32; 3]],
) -> Vec<[f32; 3]> {
    let j: Vec<[f64; 3]> = p
        .iter()
        .zip(weight)
        .map(|(p, w)| std::array::from_fn(|k| -cell_mass * (p[k] * w[k]) as f64))
        .collect();
    let mut extra = vec![[0.0f32; 3]; response.free.len()];
    pts.add_to_particles(&j, &mut extra);
    let Some(v) = response.velocities(&extra) else {
        return vec![[0.0; 3]; p.len()];
    };
    let dv: Vec<[f32; 3]> = v
        .iter()
        .zip(&response.free)
        .map(|(a, b)| std::array::from_fn(|k| a[k] - b[k]))
        .collect();
    at_points(pts, &dv).iter().map(|d| d.map(|e| -e)).collect()
}

/// The inverse of the gains `g_l + (R̃·1)_l`, `R̃ = ρ dx³ P M⁻¹ Pᵀ Ω` the fibers' lumped-mass
/// response (prescribed particles none), 0 where the fluid's gain vanishes.
fn preconditioner(
    gain: &[[f32; 3]],
    weight: &[[f32; 3]],
    pts: &LagrangianPoints,
    response: &FiberResponse,
    cell_mass: f64,
) -> Vec<[f32; 3]> {
    let fibers = &response.scratch;
    let mut share = vec![0.0f64; fibers.pos.len()];
    for c in &pts.carrier {
        share[c.a as usize] += 1.0 - c.t as f64;
        share[c.b as usize] += c.t as f64;
    }
    let mobility: Vec<f64> = share
        .iter()
        .enumerate()
        .map(|(p, s)| {
            if response.ws.constrained[p] || fibers.mass[p] <= 0.0 {
                0.0
            } else {
                s / fibers.mass[p] as f64
            }
        })
        .collect();
    pts.carrier
        .iter()
        .zip(gain.iter().zip(weight))
        .map(|(c, (g, w))| {
            let t = c.t as f64;
            let m = (1.0 - t) * mobility[c.a as usize] + t * mobility[c.b as usize];
            std::array::from_fn(|k| {
                if g[k] > 1e-6 {
                    (1.0 / (g[k] as f64 + cell_mass * w[k] as f64 * m)) as f32
                } else {
                    0.0
                }
            })
        })
        .collect()
}
