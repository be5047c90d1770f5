//! Two-way drag coupling between fibers and fluid (Genevaux, Habibi & Dischler 2003, made robust).
//!
//! At every fiber particle the fluid velocity `u(x)` is interpolated from the MAC faces with a
//! [`Kernel`] and the drag `f = C·(u(x) − v)` acts on the particle; `C` is `c·I` for
//! [`DragLaw::Constant`] or, for [`DragLaw::SlenderBody`], the anisotropic resistive-force tensor
//! `ℓ_p (ξ∥ t tᵀ + ξ⊥ (I − t tᵀ))` with the Cox (1970) coefficients per unit length ([`drag_laws`]),
//! `t` the local tangent and `ℓ_p` the particle's share of the fiber length.
//!
//! The impulse `J` the particle receives over the step goes to the fluid with the opposite sign as
//! a force density `−J/(dt·ρ·dx³)`, spread onto the faces with exactly the interpolation weights
//! (spreading is the adjoint of interpolation), so fluid and fiber impulses are equal and opposite
//! to round-off. [`DragIntegration`]:
//! - `Explicit` (the original): `J = dt·C·(u − v)`; stable only for `c·dt/m ≲ 1`.
//! - `Exponential` (default): the exact solution of the two-body relaxation
//!   `m dv/dt = C(u − v)`, `M dU/dt = −C(u − v)` over the step, with `M = ρdx³/Σw²` the fluid mass
//!   the kernel couples to the particle (`Σw²` averaged over the three components): the relative
//!   velocity decays as `exp(−c·(1/m + 1/M)·dt)` along each principal direction of `C`, and
//!   `J = (w − w⁺)/(1/m + 1/M)`. It never overshoots on either side, for any `c·dt/m`. Pinned and
//!   driven particles have `1/m = 0` (the drive absorbs the impulse). Across the axis `m`
//!   includes the fiber's added mass ([`crate::fibers::added_mass`]).
//!
//! The cylinder law is evaluated at the undisturbed velocity: the particle's own self-induced
//! velocity is estimated and added back ([`self_induced`]), so its drag does not depend on dx.
//!
//! Step order: [`couple`] runs after the fiber forces and before the fluid's body-force stage; it
//! only *accumulates* (impulses into the [`FiberWorkspace`], force density into the fluid
//! accumulator);
//! both systems are then integrated, the fluid by its stages, the fibers by
//! [`crate::fibers::integrate::integrate`].
//!
//! Determinism: particles are processed in parallel per fiber (read-only on the fluid), the
//! spreading runs one velocity component per task, each in particle order, so the sums are
//! bitwise the same for any thread count.

// Index loops over the three components read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod cylinder_drag;
mod cylinder_relaxation;
pub mod drag_laws;
mod fast_math;
pub mod immersed_boundary;
mod relaxation;
pub mod self_induced;
pub mod shared_relaxation;

pub use immersed_boundary::{CouplingMethod, ImmersedBoundaryParams};

use crate::fibers::{dot, norm, sub, FiberSet, FiberWorkspace};
/// The per-material coupling choices, defined with the fiber material they belong to.
pub use crate::fibers::{DragLaw, Kernel};
use crate::grid::peskin_delta::{peskin4_for_each, Peskin4Nodes};
use crate::grid::{trilinear_stencil, FaceMasks, GridDims, MacVelocity, Stencil8};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which way momentum flows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum CouplingMode {
    /// No coupling: fibers and fluid evolve independently.
    Off,
    /// The fluid drags the fibers; the fluid feels nothing.
    OneWay,
    /// Drag on the fibers and the equal and opposite force on the fluid.
    #[default]
    TwoWay,
}

/// Time integration of the drag over one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum DragIntegration {
    /// `J = dt·C·(u − v)` (the original); unstable for `c·dt/m ≳ 2`.
    Explicit,
    /// Exact exponential two-body relaxation; stable and monotone for any `c·dt/m`.
    #[default]
    Exponential,
    /// The exponential relaxation with the fiber's external forces held over the step: the relative
    /// velocity relaxes toward the forced equilibrium `w∞ = −m ā/c` instead of 0,
    /// `J = g w + (c dt − g) w∞`, with `ā = ΣF/Σm` the fiber's mean acceleration from
    /// `fiber_forces` (gravity net of buoyancy, penalty; the internal elastic forces cancel in the
    /// sum and stay with the implicit integrator, which treating them here explicitly would
    /// destabilize). At a steady state (terminal velocity) the drag then balances the weight
    /// exactly at any `c·dt/m`, one-way and two-way (the fluid the particle drags is held by
    /// pressure and viscosity, so `w∞` is the law's balance, not the isolated pair's
    /// `−ā/(c s)`), where `Exponential` overestimates the slip by `x/(1 − e^(−x))`, `x = c s dt`.
    ExponentialWithForces,
}

/// Coupling parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CouplingParams {
    /// Default two-way.
    pub mode: CouplingMode,
    /// Default exponential.
    pub integration: DragIntegration,
    /// Share each face's fluid mass among all the particles that spread onto it
    /// ([`shared_relaxation`]), so that the relaxation stays monotone for any number of particles
    /// per cell. Default false: each particle relaxes against its faces' fluid as if alone.
    #[serde(default)]
    pub shared_fluid_mass: bool,
    /// Evaluate the cylinder law at the undisturbed velocity: the particle's own self-induced
    /// velocity added back ([`self_induced`]), so its drag does not depend on dx (two-way only).
    /// Default true.
    #[serde(default = "default_true")]
    pub undisturbed_velocity: bool,
    /// Drag laws (default) or the no-slip immersed boundary ([`immersed_boundary`]).
    #[serde(default)]
    pub method: CouplingMethod,
    /// The immersed-boundary forcing (used by that method only).
    #[serde(default)]
    pub immersed_boundary: ImmersedBoundaryParams,
}

fn default_true() -> bool {
    true
}

impl Default for CouplingParams {
    fn default() -> Self {
        Self {
            mode: CouplingMode::default(),
            integration: DragIntegration::default(),
            shared_fluid_mass: false,
            undisturbed_velocity: true,
            method: CouplingMethod::default(),
            immersed_boundary: ImmersedBoundaryParams::default(),
        }
    }
}

/// What one coupling stage exchanged (N·s). `fibers + fluid + walls = 0` to round-off.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CouplingStats {
    /// Σ J over all fiber particles.
    pub impulse_on_fibers: [f64; 3],
    /// Impulse put into the fluid's force accumulator on faces the body-force stage updates.
    pub impulse_on_fluid: [f64; 3],
    /// Impulse that landed on fixed faces (walls, obstacles, inflow): taken by the walls.
    pub impulse_on_walls: [f64; 3],
}

impl CouplingStats {
    /// Add another substep's figures.
    pub fn accumulate(&mut self, o: &CouplingStats) {
        for a in 0..3 {
            self.impulse_on_fibers[a] += o.impulse_on_fibers[a];
            self.impulse_on_fluid[a] += o.impulse_on_fluid[a];
            self.impulse_on_walls[a] += o.impulse_on_walls[a];
        }
    }
}

/// Call `f(face index, weight)` for each face in the stencil of component `axis` at `pos`.
#[inline]
pub fn for_each_weight(
    kernel: Kernel,
    dims: &GridDims,
    axis: usize,
    pos: [f32; 3],
    periodic: [bool; 3],
    mut f: impl FnMut(usize, f32),
) {
    match kernel {
        Kernel::Trilinear => {
            for (i, w) in trilinear_stencil(dims, axis, pos, periodic) {
                f(i as usize, w);
            }
        }
        Kernel::Peskin4 => peskin4_for_each(dims, axis, pos, periodic, f),
    }
}

/// Interpolated velocity (m/s) at `pos` with `kernel`, and the mean over components of Σw².
#[inline]
pub fn interpolate(vel: &MacVelocity, kernel: Kernel, pos: [f32; 3], periodic: [bool; 3]) -> ([f32; 3], f32) {
    // The Peskin factors are shared by the three components: compute them once.
    let nodes = (kernel == Kernel::Peskin4).then(|| Peskin4Nodes::new(&vel.dims, pos, periodic));
    interpolate_with(vel, kernel, pos, periodic, nodes.as_ref(), None)
}

/// [`interpolate`] with the Peskin factors of `pos` given (`None` for the trilinear kernel), or
/// its trilinear stencils (`None`: computed here).
#[inline]
fn interpolate_with(
    vel: &MacVelocity,
    kernel: Kernel,
    pos: [f32; 3],
    periodic: [bool; 3],
    nodes: Option<&Peskin4Nodes>,
    tri: Option<[&Stencil8; 3]>,
) -> ([f32; 3], f32) {
    let mut u = [0.0f32; 3];
    let mut w2 = 0.0f32;
    if let Some(n) = nodes {
        for (axis, ua) in u.iter_mut().enumerate() {
            let (v, s2) = n.interpolate(&vel.dims, axis, &vel.c[axis]);
            *ua = v;
            w2 += s2;
        }
        return (u, w2 / 3.0);
    }
    for (axis, ua) in u.iter_mut().enumerate() {
        let field = &vel.c[axis];
        let mut add = |i: usize, w: f32| {
            *ua += w * field[i];
            w2 += w * w;
        };
        match tri {
            Some(t) => t[axis].iter().for_each(|&(i, w)| add(i as usize, w)),
            None => for_each_weight(kernel, &vel.dims, axis, pos, periodic, &mut add),
        }
    }
    (u, w2 / 3.0)
}

/// Add `value·w` for each stencil weight onto `field`; returns Σ value·w over non-fixed faces and
/// over fixed faces, in f64.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn spread(
    field: &mut [f32],
    fixed: &[u8],
    kernel: Kernel,
    dims: &GridDims,
    axis: usize,
    pos: [f32; 3],
    periodic: [bool; 3],
    value: f32,
) -> (f64, f64) {
    spread_into(field, 0, fixed, kernel, dims, axis, pos, periodic, (None, None), value)
}

/// [`spread`] into `part`, the slice of the component starting at face `offset` (which must
/// hold the whole stencil), with the Peskin factors or the trilinear stencils of `pos` given
/// (`None`: computed here).
#[inline]
#[allow(clippy::too_many_arguments)]
fn spread_into(
    part: &mut [f32],
    offset: usize,
    fixed: &[u8],
    kernel: Kernel,
    dims: &GridDims,
    axis: usize,
    pos: [f32; 3],
    periodic: [bool; 3],
    cached: shared_relaxation::Cached,
    value: f32,
) -> (f64, f64) {
    // Σ over the stencil of value·w, split by the faces' kind (f32 per particle, f64 across).
    if let Some(n) = cached.0 {
        let (free, walls) = n.spread(dims, axis, part, offset, fixed, value);
        return (free as f64, walls as f64);
    }
    let (mut free, mut walls) = (0.0f32, 0.0f32);
    let mut add = |i: usize, w: f32| {
        let add = w * value;
        part[i - offset] += add;
        if fixed[i] == 0 {
            free += add;
        } else {
            walls += add;
        }
    };
    match cached.1 {
        Some(t) => t[axis].iter().for_each(|&(i, w)| add(i as usize, w)),
        None => for_each_weight(kernel, dims, axis, pos, periodic, add),
    }
    (free as f64, walls as f64)
}

/// Per-particle drag coefficients `(c∥, c⊥)` (kg/s) and unit tangent of fiber `f`, particle `p`,
/// relative velocity `w` (m/s; only the cylinder law depends on it: its secant coefficients),
/// fluid density `rho` (kg/m³) and kinematic viscosity `nu` (m²/s). `undisturbed`: the particle's
/// line factor along `w` and its fiber's self-mobility, to evaluate the cylinder law at the
/// undisturbed velocity ([`self_induced`]).
#[inline]
#[allow(clippy::too_many_arguments)]
fn particle_drag(
    fibers: &FiberSet,
    f: usize,
    p: usize,
    rho: f32,
    nu: f32,
    fiber_len: f32,
    w: [f32; 3],
    undisturbed: Option<(f32, &self_induced::SelfMobility)>,
    cylinder: Option<&cylinder_drag::CylinderLaw>,
) -> (f32, f32, [f32; 3]) {
    let mu = rho * nu;
    let r = fibers.fiber_range(f);
    let mat = &fibers.materials[f];
    let n = r.len();
    if n == 1 {
        let c = match mat.drag {
            DragLaw::Constant { c } => c,
            DragLaw::SlenderBody | DragLaw::Cylinder { .. } => drag_laws::stokes_sphere(mu, mat.radius),
        };
        return (c, c, [0.0; 3]);
    }
    let (a, b) = fibers.neighbours(f, p);
    let d = sub(fibers.pos[b], fibers.pos[a]);
    let l = norm(d);
    let tangent = || {
        if l > 0.0 {
            [d[0] / l, d[1] / l, d[2] / l]
        } else {
            [0.0; 3]
        }
    };
    let share = || fibers.length_share(f, p);
    match mat.drag {
        DragLaw::Constant { c } => (c, c, tangent()),
        DragLaw::SlenderBody => {
            let share = share();
            let (xi_par, xi_perp) = drag_laws::cox1970(mu, mat.radius, fiber_len);
            (xi_par * share, xi_perp * share, tangent())
        }
        DragLaw::Cylinder {
            normal_cd,
            tangential_cd,
        } => {
            let (t, wt, wn) = cylinder_split(d, l, w);
            let over = cylinder_drag::CylinderOverrides {
                normal: normal_cd,
                tangential: tangential_cd,
            };
            let own;
            let cyl = match cylinder {
                Some(c) => c,
                None => {
                    own = cylinder_drag::CylinderLaw::new(rho, nu, mat.radius, fiber_len, over);
                    &own
                }
            };
            // Per unit length, the particle's length share applied once at the end (the
            // correction's `K c` takes it with the self-mobility).
            let share = share();
            let law = |ut: f32, un: f32| cyl.secant(ut, un);
            let (c_par, c_perp) = match undisturbed {
                Some((load, mobility)) => {
                    self_induced::undisturbed_coefficients(wt, wn, |speed| mobility.at(load * share, speed), law)
                }
                None => law(wt, wn),
            };
            (c_par * share, c_perp * share, t)
        }
    }
}

/// The cylinder law's unit tangent from the segment `d` of length `l` between the particle's
/// neighbours (its reciprocal length taken once), and the tangential and normal speeds `|w·t|`,
/// `|w − (w·t) t|` (m/s) of the relative velocity `w`.
#[inline]
fn cylinder_split(d: [f32; 3], l: f32, w: [f32; 3]) -> ([f32; 3], f32, f32) {
    let t = if l > 0.0 {
        let inv = 1.0 / l;
        d.map(|x| x * inv)
    } else {
        [0.0; 3]
    };
    let wt = dot(w, t);
    let wn = norm(sub(w, [wt * t[0], wt * t[1], wt * t[2]]));
    (t, wt.abs(), wn)
}

/// The coupling stage: compute every particle's drag impulse over `dt` into `ws.impulse` and add
/// the opposite force density (m/s²) to `force` (two-way mode).
/// `density` ρ (kg/m³) and `viscosity` ν (m²/s) are the fluid's; `fixed` faces are the ones the
/// body-force stage will not update (their share is reported as taken by the walls).
#[allow(clippy::too_many_arguments)]
pub fn couple(
    fibers: &FiberSet,
    ws: &mut FiberWorkspace,
    vel: &MacVelocity,
    force: &mut MacVelocity,
    masks: &FaceMasks,
    params: &CouplingParams,
    periodic: [bool; 3],
    density: f32,
    viscosity: f32,
    dt: f32,
) -> CouplingStats {
    if ws.impulse.len() != fibers.pos.len() {
        ws.prepare(fibers);
    }
    let mut stats = CouplingStats::default();
    if params.mode == CouplingMode::Off || params.method != CouplingMethod::Drag || fibers.pos.is_empty() {
        ws.impulse.iter_mut().for_each(|j| *j = [0.0; 3]);
        return stats;
    }
    let dims = vel.dims;
    let cell_mass = density * dims.dx * dims.dx * dims.dx;
    let two_way = params.mode == CouplingMode::TwoWay;
    let (impulse, constrained, force_on) = (&mut ws.impulse, &ws.constrained, &ws.force);
    // Peskin factors of every particle, computed once for interpolation and spreading.
    let any_peskin = fibers.materials.iter().any(|m| m.kernel == Kernel::Peskin4);
    let mut nodes: Vec<Option<Peskin4Nodes>> = vec![None; if any_peskin { fibers.pos.len() } else { 0 }];
    // Shared fluid mass: the Peskin factors first, then every particle's weights onto the faces.
    let shared = two_way && params.shared_fluid_mass;
    let undisturbed = two_way
        && params.undisturbed_velocity
        && fibers
            .materials
            .iter()
            .any(|m| matches!(m.drag, DragLaw::Cylinder { .. }));
    let loaded = shared || undisturbed;
    let load = &mut ws.face_load;
    // Loaded: the trilinear stencils of every particle, computed once with the load for the
    // interpolation, the clearing and the spreading.
    let no_stencils: [Vec<Stencil8>; 3] = Default::default();
    if loaded {
        if any_peskin {
            nodes.par_iter_mut().enumerate().for_each(|(p, slot)| {
                if fibers.materials[fibers.fiber_of(p)].kernel == Kernel::Peskin4 {
                    *slot = Some(Peskin4Nodes::new(&dims, fibers.pos[p], periodic));
                }
            });
        }
        shared_relaxation::spread_weights(fibers, &dims, periodic, &nodes, &mut ws.stencils, load);
    }
    let tri = if loaded { &ws.stencils } else { &no_stencils };
    {
        let stage = relaxation::FiberStage {
            fib: fibers,
            vel,
            load: &*load,
            tri,
            constrained,
            force_on,
            params,
            periodic,
            density,
            viscosity,
            dt,
            cell_mass,
            two_way,
            shared,
            undisturbed,
        };
        let fib = fibers;
        let mut chunks = crate::fibers::split_by_offsets(impulse, &fib.offsets);
        let mut node_chunks = if any_peskin {
            crate::fibers::split_by_offsets(&mut nodes, &fib.offsets)
        } else {
            (0..chunks.len()).map(|_| &mut [][..]).collect()
        };
        let mobility = &mut ws.mobility;
        if loaded {
            mobility.resize(fib.pos.len(), [0.0; 7]);
        }
        let mut mob_chunks = if loaded {
            crate::fibers::split_by_offsets(mobility, &fib.offsets)
        } else {
            (0..chunks.len()).map(|_| &mut [][..]).collect()
        };
        chunks
            .par_iter_mut()
            .zip(node_chunks.par_iter_mut())
            .zip(mob_chunks.par_iter_mut())
            .enumerate()
            .for_each(|(f, ((out, nd), mob))| {
                relaxation::fiber_impulses(&stage, f, out, nd, mob);
            });
    }
    if loaded {
        shared_relaxation::clear_weights(fibers, &dims, periodic, (&nodes, tri), load);
    }
    for j in impulse.iter() {
        for a in 0..3 {
            stats.impulse_on_fibers[a] += j[a] as f64;
        }
    }
    if two_way {
        let sums = spread_reaction(fibers, impulse, (&nodes, tri), force, masks, periodic, dt, cell_mass);
        let k = (dt * cell_mass) as f64;
        for (a, (free, walls)) in sums.into_iter().enumerate() {
            stats.impulse_on_fluid[a] = free * k;
            stats.impulse_on_walls[a] = walls * k;
        }
    }
    stats
}

/// Spread `−impulse/(dt·ρdx³)` of every particle onto the faces of `force` with its fiber's
/// kernel (`cached`: the Peskin factors of each particle, empty when no fiber uses that kernel,
/// and the trilinear stencils, empty when not computed);
/// per component, `(Σ over non-fixed faces, Σ over fixed faces)` of what was spread, in f64.
#[allow(clippy::too_many_arguments)]
fn spread_reaction(
    fibers: &FiberSet,
    impulse: &[[f32; 3]],
    cached: shared_relaxation::CachedAll,
    force: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    dt: f32,
    cell_mass: f32,
) -> Vec<(f64, f64)> {
    let (fib, imp, dims) = (fibers, impulse, force.dims);
    let scale = -1.0 / (dt * cell_mass);
    // The particles whose stencils lie wholly below the middle z-layer and those wholly above
    // it are spread concurrently into the two halves of each component; the few in between
    // follow. Both kernels reach at most 2.5 cells from a particle (Peskin: layers
    // ⌊g − ½⌋ − 1 … ⌊g − ½⌋ + 2 for g = z/dx), so 3 cells of margin from the middle layer and
    // from the z walls (where a periodic stencil would wrap) settle every component at once.
    // The split depends only on the data, so every face receives its contributions in the
    // same order for any thread count.
    let mid = dims.n[2] / 2;
    let (lo_max, hi_max) = (mid as f32 - 3.0, dims.n[2] as f32 - 3.0);
    let sides: Vec<u8> = fib
        .pos
        .iter()
        .map(|p| {
            let g = p[2] / dims.dx;
            if g >= 3.0 && g < lo_max {
                0
            } else if g - 3.0 >= mid as f32 && g < hi_max {
                1
            } else {
                2
            }
        })
        .collect();
    force
        .c
        .par_iter_mut()
        .enumerate()
        .map(|(axis, field)| {
            let fixed = &masks.fixed[axis];
            let sxy = dims.face_shape(axis)[0] * dims.face_shape(axis)[1];
            let spread_side = |part: &mut [f32], offset: usize, which: u8| {
                let (mut free, mut walls) = (0.0f64, 0.0f64);
                for f in 0..fib.fiber_count() {
                    let kernel = fib.materials[f].kernel;
                    for p in fib.fiber_range(f) {
                        let value = imp[p][axis] * scale;
                        if value == 0.0 || sides[p] != which {
                            continue;
                        }
                        let node = shared_relaxation::cached_of(cached, p);
                        let (a, b) = spread_into(
                            part, offset, fixed, kernel, &dims, axis, fib.pos[p], periodic, node, value,
                        );
                        free += a;
                        walls += b;
                    }
                }
                (free, walls)
            };
            let (lo, hi) = field.split_at_mut(mid * sxy);
            let ((f0, w0), (f1, w1)) = rayon::join(|| spread_side(lo, 0, 0), || spread_side(hi, mid * sxy, 1));
            let (f2, w2) = spread_side(field, 0, 2);
            (f0 + f1 + f2, w0 + w1 + w2)
        })
        .collect()
}

/// The drag impulse (N·s) over `dt` for drag coefficients `(c∥, c⊥)` (kg/s) along and across the
/// unit tangent `t`, relative velocity `w = u − v` and `s = 1/m + 1/M` (1/kg) along and across
/// `t` (across, `m` includes the added mass): each part of `w`
/// relaxes exactly (`Exponential`) or is taken at its start (`Explicit`). `inv_s`: `1/s` when
/// both parts of `s` are that one value (the shared fluid mass), computed once for the fiber.
#[inline]
fn drag_impulse(
    c: (f32, f32),
    t: [f32; 3],
    w: [f32; 3],
    s: (f32, f32),
    inv_s: Option<f32>,
    integration: DragIntegration,
    dt: f32,
) -> [f32; 3] {
    let (c_par, c_perp) = c;
    let (s_par, s_perp) = s;
    let wt = dot(w, t);
    let w_par = [wt * t[0], wt * t[1], wt * t[2]];
    let w_perp = sub(w, w_par);
    let (g_par, g_perp) = match integration {
        DragIntegration::Explicit => (c_par * dt, c_perp * dt),
        DragIntegration::Exponential | DragIntegration::ExponentialWithForces => {
            let g = |c: f32, s: f32| match inv_s {
                _ if !(s > 0.0) => c * dt,
                Some(inv) => -(-c * s * dt).exp_m1() * inv,
                None => -(-c * s * dt).exp_m1() / s,
            };
            (g(c_par, s_par), g(c_perp, s_perp))
        }
    };
    [
        g_par * w_par[0] + g_perp * w_perp[0],
        g_par * w_par[1] + g_perp * w_perp[1],
        g_par * w_par[2] + g_perp * w_perp[2],
    ]
}
