//! The `contact` stage: fiber–fiber and self collision, and frictional contact with obstacles and
//! the domain walls, resolved after `fiber_integrate` by projection, its impulses passed through
//! the fibers' implicit solve.
//!
//! # Geometry
//! Every segment is a capsule of its fiber's radius `r` ([`super::FiberMaterial::radius`]); two
//! capsules touch when their axes are closer than `r₁ + r₂ + thickness` ([`ContactParams::thickness`],
//! a margin, default 0). A single-particle fiber is a sphere. Segments `s`, `s'` of the same fiber
//! are skipped when `|s − s'| ≤ exclusion` ([`ContactParams::exclusion`], default 2, at least 1, since
//! neighbours share a particle; around a ring, whose closing segment joins its last particle to its
//! first, `|s − s'|` is counted the shorter way, so the seam is no exception): the excluded arc length is `exclusion` segments, so a bent fiber
//! does not collide with itself at rest as long as its radius of curvature stays above about
//! `(r + thickness/2)/sin(θ)` with `θ` the turning per segment. Particles touch a non-periodic domain
//! wall or an obstacle (box, sphere) when their distance to it is below `r + thickness`.
//!
//! # Method: projection, with the impulses passed through the implicit solve
//! The integrator's implicit solve is banded per fiber; contacts couple fibers arbitrarily, which
//! a banded solve cannot hold. The stage therefore runs after it: a projection ([`response`])
//! finds the contact impulses that remove the overlaps (Gauss–Seidel in a fixed order: fiber pairs
//! in increasing segment index, then particle–surface contacts, [`ContactParams::iterations`]
//! sweeps), with exact Coulomb friction at rest and in sliding and no contact stiffness to choose.
//! How the impulses act is [`ContactParams::response`]:
//! - [`ContactResponse::Implicit`] (default, with the implicit integrator): each fiber responds to
//!   them through the implicit step's own matrix ([`implicit`]), as if they had been in the
//!   backward-Euler right-hand side, so a stiff fiber moves as a whole instead of being bent at the
//!   contact. [`ContactParams::passes`] passes of projection and response, then one projection of
//!   the remainder: with the particles' masses on fibers soft in bending (`ω·dt ≤ 1` for a
//!   particle bent between its neighbours, `ω² = 6 EI / (μ ℓ⁴)`), which bend there without storing
//!   much; through the implicit response and on positions alone (velocities unchanged) on stiff
//!   ones, which moved at their contact particles alone would be kinked and spring back at about
//!   `overlap / dt` in the next step (a dense tangle at rest would not stay at rest).
//! - [`ContactResponse::Projection`]: positions moved by the projection with the particles' masses
//!   as weights, velocities by `Δx/dt`. Cheapest; unconditionally stable, but it stores elastic
//!   energy in stiff fibers (ω·dt ≫ 1), which the integrator then releases partly as motion.
//!
//! # Broad phase ([`broad_phase`], [`verlet`]) and the cost of the projection
//! A uniform grid over swept capsule boxes, O(n), parallel and identical for any thread count,
//! run only when a candidate list kept across steps with a skin (Verlet's neighbour list) no
//! longer covers the boxes' relative motion; the list's pairs are tested and ordered as the grid
//! orders them, so the candidates are those of a grid every step. The projection itself is
//! sequential (Gauss–Seidel), which keeps the whole stage bitwise deterministic. A constraint
//! found apart by a gap is skipped until its particles have moved by half that gap in all (a
//! segment distance changes by at most the sum of its ends' displacements), across the passes;
//! with one substep, a sweep after the first visits only the constraints in contact before and
//! those whose particles moved (`sweeps.rs`); a sweep that finds no contact ends the substep's
//! sweeps; the substeps replay only the particles of candidate constraints; a fiber's factor for
//! the implicit response is made when a contact first needs it. None of these changes a result.
//!
//! # No tunnelling
//! When the particles of a candidate capsule pair moved relative to each other, or a particle
//! with a candidate surface moved, by more than half the smallest contact radius `r_min` in the
//! step, the stage replays the step's straight-line motion in `ceil(travel / (r_min/2))` contact
//! substeps (`travel` the largest such motion; at most [`ContactParams::max_substeps`]),
//! projecting after each, so no capsule crosses another between two projections. Fibers far from
//! anything, and the common motion of a pair (a tangle falling as a whole), take no substeps. Beyond that cap (a particle faster than `max_substeps · r_min / (2 dt)`) crossings
//! can be missed. The broad phase is done once per step on the swept boxes.
//!
//! # Limits (measured by the tests)
//! - Energy (`tests/fibers_contact_momentum.rs`, two free fibers colliding in vacuum): with the
//!   implicit response the total mechanical energy never exceeded its initial value (to 1e-6),
//!   for the default fibers and for fibers 10⁴× stiffer in bending and 100× in stretch, at
//!   dt = 1 ms and 0.1 ms; with one pass instead of four the stiff pair peaked at 1.38×. With the
//!   projection response it peaked at 13× at dt = 1 ms (default fibers).
//! - Penetration is the residual of a few sweeps: below 5% of the radius for a fiber resting
//!   across another under gravity; deep stacks need more [`ContactParams::iterations`]. A resting
//!   contact with no margin flickers between touching and not (speeds ~4e-4 m/s); a `thickness`
//!   of 10% of `r` and one implicit pass hold it below 1e-4 m/s, four passes leave ~1.8e-4 m/s.
//! - A coiling rope piles on itself without coming closer than 0.95·2r with a margin of 0.1 r and
//!   the default four sweeps (`tests/fibers_contact_self.rs`); without the margin it reached ~0.94.
//! - Obstacles are touched by particles, not whole segments: segments should be shorter than the
//!   obstacles' features.
//! - Cost: the projection is sequential; `benches/contact.rs` reports µs per segment and step.
//!
//! The penalty force of `fiber_forces` still acts (inside `r`); set `penalty_stiffness = 0` to
//! leave walls and obstacles to this stage alone.

pub mod broad_phase;
pub mod capsule;
pub mod implicit;
mod passes;
pub mod response;
mod substeps;
mod sweeps;
pub mod verlet;

use super::forces::FiberEnvironment;
use super::{FiberIntegrator, FiberParams, FiberSet, FiberWorkspace};
use broad_phase::{Aabb, BroadPhase};
use implicit::{ImplicitWorkspace, Setup};
use passes::{last_pass_weights, limit_overshoot, prepare_implicit};
use rayon::prelude::*;
use response::{project_pair, project_surface, Applied, Lazy, Particles, Surface};
use serde::{Deserialize, Serialize};
use substeps::{replay, substep_count};
use sweeps::{full_sweep, record, Sweeps, Walls};
use verlet::VerletList;

/// Contact parameters (SI). Defaults: off, so a simulation without a `contact` table is unchanged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContactParams {
    /// Run the contact stage. Default false.
    pub enabled: bool,
    /// Contacts between non-excluded segments of the same fiber. Default true.
    pub self_collision: bool,
    /// Coulomb friction coefficient μ of the walls, of obstacles without their own entry in
    /// `obstacle_friction`, and of fibers whose material gives none. Default 0.3.
    pub friction: f32,
    /// μ per obstacle, in the order of the obstacles; missing entries use `friction`. Default empty.
    pub obstacle_friction: Vec<f32>,
    /// Contact margin (m) added to the sum of radii. Default 0.
    pub thickness: f32,
    /// Segments of one fiber whose indices differ by at most this do not collide. Default 2 (≥ 1).
    pub exclusion: u32,
    /// Gauss–Seidel sweeps per contact substep. Default 4.
    pub iterations: u32,
    /// Largest number of contact substeps per step (see the module doc). Default 16.
    pub max_substeps: u32,
    /// How the corrections reach the fibers (see the module doc). Default `Implicit`.
    pub response: ContactResponse,
    /// Detection–projection–response passes per step with the implicit response (≥ 1; the
    /// projection response always takes one). Default 4.
    pub passes: u32,
}

/// How the contact stage's corrections act on the fibers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactResponse {
    /// As impulses through the implicit integrator's matrix ([`implicit`]): stiff fibers respond
    /// as a whole and the stage does not store elastic energy. Falls back to `Projection` with
    /// the symplectic integrator.
    #[default]
    Implicit,
    /// Positions moved by the projection itself, velocities by `Δx/dt`: cheapest; stores elastic
    /// energy in stiff fibers.
    Projection,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            enabled: false,
            self_collision: true,
            friction: 0.3,
            obstacle_friction: Vec::new(),
            thickness: 0.0,
            exclusion: 2,
            iterations: 4,
            max_substeps: 16,
            response: ContactResponse::Implicit,
            passes: 4,
        }
    }
}

/// What the stage found in a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactStats {
    /// Constraints (capsule pairs and particle–surface pairs) within the contact distance at the
    /// last contact substep.
    pub contacts: usize,
    /// Largest overlap `r₁ + r₂ − distance` (m) left after the projection, 0 when none.
    pub max_penetration: f32,
    /// Contact substeps taken.
    pub substeps: usize,
}

/// A segment: its two particles (the same one for a bead), its fiber and its index in the fiber.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Segment {
    ends: [usize; 2],
    fiber: u32,
    local: u32,
    /// The segment count of a closed fiber (a ring), whose segment indices wrap; 0 when open.
    ring: u32,
}

impl Segment {
    /// Segments apart along the fiber: `|s − s'|`, around a ring the shorter way.
    #[inline]
    fn apart(&self, other: &Segment) -> u32 {
        let d = self.local.abs_diff(other.local);
        if self.ring > 0 {
            d.min(self.ring - d)
        } else {
            d
        }
    }
}

/// Scratch of the contact stage; never serialized.
#[derive(Clone, Debug, Default)]
pub struct ContactWorkspace {
    broad: BroadPhase,
    segments: Vec<Segment>,
    boxes: Vec<Aabb>,
    start: Vec<[f32; 3]>,
    cur: Vec<[f32; 3]>,
    prev: Vec<[f32; 3]>,
    delta: Vec<[f32; 3]>,
    imp: Vec<[f32; 3]>,
    applied: Vec<Applied>,
    budget: Vec<f32>,
    fiber_of: Vec<u32>,
    root: Vec<u32>,
    scale: Vec<f32>,
    inv_mass: Vec<f32>,
    comp: Vec<[f32; 6]>,
    next: Vec<[f32; 9]>,
    use_next: bool,
    active: Vec<bool>,
    implicit: ImplicitWorkspace,
    radius: Vec<f32>,
    mu: Vec<f32>,
    in_contact: Vec<bool>,
    moved: Vec<f32>,
    free: Vec<f32>,
    quads: Vec<[u32; 4]>,
    listed: Vec<bool>,
    candidates: Vec<u32>,
    stiff: Vec<bool>,
    sweeps: Sweeps,
    shifted: Vec<u32>,
    verlet: VerletList,
    /// The segments and the exclusion rule the list was made for.
    list_for: (Vec<Segment>, (bool, u32)),
}

impl ContactWorkspace {
    /// Per particle, whether it belonged to a constraint within the contact distance during the
    /// last call of [`resolve`] (a capsule pair: the particles with a weight on its closest
    /// points; a surface contact: its particle).
    pub fn in_contact(&self) -> &[bool] {
        &self.in_contact
    }
    /// How many times the candidate list kept across steps has been built ([`verlet`]).
    pub fn list_builds(&self) -> usize {
        self.verlet.builds
    }
}

const PARTICLE_CHUNK: usize = 4096;

/// Particle–surface pairs: the particle and the surface.
type SurfacePairs = Vec<(u32, Surface)>;

/// The `contact` stage over a step of `dt`: `fibers.pos`/`vel` are the integrator's result and are
/// corrected in place; `fws.constrained` marks the prescribed particles (never moved). The contact
/// parameters are `params.contact`; the rest of `params` gives the implicit response its matrix.
pub fn resolve(
    fibers: &mut FiberSet,
    fws: &FiberWorkspace,
    params: &FiberParams,
    env: &FiberEnvironment,
    dt: f32,
    ws: &mut ContactWorkspace,
) -> ContactStats {
    let n = fibers.pos.len();
    ws.in_contact.clear();
    ws.in_contact.resize(n, false);
    if n == 0 {
        return ContactStats::default();
    }
    let cp = &params.contact;
    let th = cp.thickness;
    prepare(fibers, fws, cp, dt, ws);
    let r_min = ws.radius.iter().copied().fold(f32::INFINITY, f32::min) + 0.5 * th;

    let (pairs, surfaces) = candidates(fibers, env, cp, r_min, ws);
    let substeps = substep_count(&fibers.pos, &ws.start, &ws.quads, &surfaces, r_min, cp.max_substeps);
    if substeps == 1 {
        ws.sweeps.index(n, &ws.quads, &surfaces);
    }

    ws.budget.clear();
    ws.budget.resize(pairs.len() + surfaces.len(), 0.0);
    let implicit = cp.response == ContactResponse::Implicit && params.integrator == FiberIntegrator::ImplicitEuler;
    let passes = if implicit { cp.passes.max(1) } else { 1 };
    ws.comp.clear();
    ws.comp.extend(ws.inv_mass.iter().map(|&w| [w, w, w, 0.0, 0.0, 0.0]));
    ws.use_next = false;
    if implicit {
        prepare_implicit(fibers, &pairs, &surfaces, ws);
    }
    let mut stats = ContactStats {
        substeps,
        ..Default::default()
    };
    // With the implicit response, a last pass projects what overlap is left directly.
    let total = if implicit { passes + 1 } else { 1 };
    for pass in 0..total {
        let through_solve = implicit && pass < passes;
        if implicit && pass == passes {
            last_pass_weights(fibers, dt, ws);
        }
        let setup = Setup {
            fibers,
            fws,
            penalty_stiffness: params.penalty_stiffness,
            dt,
        };
        let contacts = project(setup, cp, env, &surfaces, substeps, pass == 0, ws);
        if pass == 0 {
            stats.contacts = contacts;
        }
        if ws.imp.iter().all(|d| *d == [0.0; 3]) {
            break;
        }
        if implicit {
            // The fibers that take an impulse through their factor have it.
            let (imp, stiff) = (&ws.imp, &ws.stiff);
            let want =
                |f: usize| (through_solve || stiff[f]) && imp[fibers.fiber_range(f)].iter().any(|d| *d != [0.0; 3]);
            ws.implicit
                .ensure_all(&setup, &ws.inv_mass, want, &mut ws.comp, &mut ws.next);
        }
        let factors = implicit.then_some(&ws.implicit);
        let through = (!through_solve).then_some(&ws.stiff[..]);
        implicit::respond(fibers, factors, through, &ws.inv_mass, &ws.imp, &mut ws.delta);
        if through_solve {
            limit_overshoot(&fibers.pos, ws);
            // The unused friction budgets shrink with the impulses that earned them.
            for (id, b) in ws.budget.iter_mut().enumerate() {
                let i = match pairs.get(id) {
                    Some(&(s, _)) => ws.segments[s as usize].ends[0],
                    None => surfaces[id - pairs.len()].0 as usize,
                };
                *b *= ws.scale[ws.root[ws.fiber_of[i] as usize] as usize];
            }
        }
        // The velocity change is taken from the response itself, not from the difference of two
        // nearby positions, so that the momentum balance survives the f32 round-off of positions.
        for i in 0..n {
            let d = ws.delta[i];
            if d != [0.0; 3] {
                let moves = through_solve || !implicit || !ws.stiff[ws.fiber_of[i] as usize];
                for a in 0..3 {
                    if moves {
                        fibers.vel[i][a] += d[a] / dt;
                    }
                    fibers.pos[i][a] += d[a];
                }
            }
        }
    }
    stats.max_penetration = max_penetration(&fibers.pos, &ws.radius, &ws.segments, &pairs, &surfaces, env);
    stats
}

/// The step's candidate constraints: capsule pairs from the broad phase over the segments'
/// swept, inflated boxes (from a list kept across steps with a skin of `2 r_min`, [`verlet`]),
/// done once per step for every pass, and particle–surface pairs; `ws.quads` and
/// `ws.candidates` (the particles they read, in increasing order) are filled.
fn candidates(
    fibers: &FiberSet,
    env: &FiberEnvironment,
    cp: &ContactParams,
    r_min: f32,
    ws: &mut ContactWorkspace,
) -> (Vec<(u32, u32)>, SurfacePairs) {
    let (n, th, slack) = (fibers.pos.len(), cp.thickness, 0.5 * r_min);
    let (pos, start, radius) = (&fibers.pos, &ws.start, &ws.radius);
    ws.boxes.clear();
    ws.boxes.extend(ws.segments.iter().map(|s| {
        let [a, b] = s.ends;
        let pad = radius[a] + 0.5 * th + slack;
        let pts = [pos[a], pos[b], start[a], start[b]];
        Aabb {
            lo: [0, 1, 2].map(|k| pts.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min) - pad),
            hi: [0, 1, 2].map(|k| pts.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max) + pad),
        }
    }));
    let segs = &ws.segments;
    let (self_collision, exclusion) = (cp.self_collision, cp.exclusion);
    if ws.list_for.0 != ws.segments || ws.list_for.1 != (self_collision, exclusion) {
        ws.verlet.invalidate();
        ws.list_for.0.clone_from(&ws.segments);
        ws.list_for.1 = (self_collision, exclusion);
    }
    let pairs = ws.verlet.pairs(&mut ws.broad, &ws.boxes, 2.0 * r_min, |i, j| {
        let (s, t) = (&segs[i], &segs[j]);
        s.fiber != t.fiber || (self_collision && s.apart(t) > exclusion)
    });
    let surfaces = surface_candidates(pos, start, radius, env, th + slack);
    ws.quads.clear();
    ws.quads.extend(pairs.iter().map(|&(i, j)| {
        let (a, b) = (segs[i as usize].ends, segs[j as usize].ends);
        [a[0], a[1], b[0], b[1]].map(|x| x as u32)
    }));
    ws.listed.clear();
    ws.listed.resize(n, false);
    for &i in ws.quads.iter().flatten().chain(surfaces.iter().map(|(i, _)| i)) {
        ws.listed[i as usize] = true;
    }
    ws.candidates.clear();
    ws.candidates.extend((0..n as u32).filter(|&i| ws.listed[i as usize]));
    (pairs, surfaces)
}

/// Per-particle radius, friction, inverse mass (0 when prescribed) and the step's start positions
/// `x − dt·v`; the segment list.
fn prepare(fibers: &FiberSet, fws: &FiberWorkspace, params: &ContactParams, dt: f32, ws: &mut ContactWorkspace) {
    let n = fibers.pos.len();
    ws.radius.clear();
    ws.fiber_of.clear();
    ws.mu.clear();
    ws.segments.clear();
    for f in 0..fibers.fiber_count() {
        let r = fibers.fiber_range(f);
        let mat = &fibers.materials[f];
        let mu = mat.friction.unwrap_or(params.friction);
        ws.radius.extend(r.clone().map(|_| mat.radius));
        ws.fiber_of.extend(r.clone().map(|_| f as u32));
        ws.mu.extend(r.clone().map(|_| mu));
        let (first, len) = (r.start, r.len());
        let ring = if fibers.is_closed(f) { len } else { 0 };
        let segs = len.saturating_sub(1).max(1) + usize::from(ring > 0);
        // A ring's closing segment returns to its first particle; a lone bead is one sphere.
        let end = |s: usize| {
            if s + 1 < len {
                first + s + 1
            } else if ring > 0 {
                first
            } else {
                first + len - 1
            }
        };
        ws.segments.extend((0..segs).map(|s| Segment {
            ends: [first + s, end(s)],
            fiber: f as u32,
            local: s as u32,
            ring: ring as u32,
        }));
    }
    ws.inv_mass.clear();
    ws.inv_mass.extend((0..n).map(|i| {
        let m = fibers.mass[i];
        if fws.constrained.get(i).copied().unwrap_or(false) || !(m > 0.0) {
            0.0
        } else {
            1.0 / m
        }
    }));
    ws.start.clear();
    ws.start.extend(
        fibers
            .pos
            .iter()
            .zip(&fibers.vel)
            .map(|(x, v)| [0, 1, 2].map(|a| x[a] - dt * v[a])),
    );
}

/// One projection of the candidate constraints on the current positions, replaying the step's
/// straight-line motion from `ws.start` in `substeps` pieces; the summed impulses (× dt) land in
/// `ws.imp`. Returns the constraints in contact in the first sweep of the last substep.
fn project(
    setup: Setup,
    params: &ContactParams,
    env: &FiberEnvironment,
    surfaces: &[(u32, Surface)],
    substeps: usize,
    first: bool,
    ws: &mut ContactWorkspace,
) -> usize {
    let fibers = setup.fibers;
    let (pos, th) = (&fibers.pos, params.thickness);
    let tol = begin_projection(pos, surfaces.len(), first, ws);
    let mu_of = |s: Surface| match s {
        Surface::Wall { .. } => params.friction,
        Surface::Obstacle(k) => params.obstacle_friction.get(k).copied().unwrap_or(params.friction),
    };
    let walls = Walls {
        extent: env.extent,
        obstacles: env.obstacles,
        mu_of,
        thickness: th,
    };
    let mut contacts = 0;
    // After the first pass, with one substep, only the constraints of the particles the response
    // moved, and those in contact at the last sweep, need a visit in the first sweep.
    let carried = !first && substeps == 1;
    for k in 1..=substeps {
        replay(pos, k, substeps, carried, ws);
        let (free, pairs) = (&mut ws.free, &ws.quads);
        let mut p = Particles {
            cur: &mut ws.cur,
            delta: &mut ws.delta,
            imp: &mut ws.imp,
            prev: &ws.prev,
            comp: &mut ws.comp,
            inv_mass: &ws.inv_mass,
            next: ws.use_next.then_some(&mut ws.next[..]),
            lazy: ws.use_next.then_some(Lazy {
                ws: &mut ws.implicit,
                setup,
                inv_mass: &ws.inv_mass,
                fiber_of: &ws.fiber_of,
            }),
            radius: &ws.radius,
            mu: &ws.mu,
            budget: &mut ws.budget,
            log: &mut ws.applied,
            logging: false,
            touched: &mut ws.in_contact,
            moved: &mut ws.moved,
            shifted: &mut ws.shifted,
            track: false,
        };
        for it in 0..params.iterations {
            p.logging = k == substeps && it + 1 == params.iterations;
            // The next sweep (a later one of the substep, or the next pass's first) takes the
            // due constraints alone.
            // With several substeps (fast relative motion) most candidates move in every
            // sweep and full sweeps cost less than the bookkeeping.
            let list_next = substeps == 1;
            p.track = list_next;
            let visit = |id: usize, moved_now: &mut Vec<u32>| {
                let c = if let Some(q) = pairs.get(id) {
                    let q = q.map(|x| x as usize);
                    let moved = p.moved[q[0]] + p.moved[q[1]] + p.moved[q[2]] + p.moved[q[3]];
                    if moved < free[id] {
                        return 0;
                    }
                    let touch = project_pair(&mut p, id, [q[0], q[1]], [q[2], q[3]], th);
                    record(touch, &mut free[id], moved, tol)
                } else {
                    let (i, s) = surfaces[id - pairs.len()];
                    let (mu, i) = ((walls.mu_of)(s), i as usize);
                    let moved = p.moved[i];
                    if moved < free[id] {
                        return 0;
                    }
                    let touch = project_surface(&mut p, id, i, s, env.extent, env.obstacles, mu, th);
                    record(touch, &mut free[id], moved, tol)
                };
                moved_now.append(p.shifted);
                c
            };
            let total = pairs.len() + surfaces.len();
            let count = if list_next {
                let full = it == 0 && !carried;
                ws.sweeps.sweep(full, true, total, visit)
            } else {
                full_sweep(&mut p, pairs, surfaces, free, tol, &walls)
            };
            if it == 0 && k == substeps {
                contacts = count as usize;
            }
            // A sweep that found no contact changed nothing: the next ones would repeat it.
            if count == 0 {
                break;
            }
        }
    }
    contacts
}

/// Reset the projection's per-pass arrays (and, at the first pass, those carried over: `cur`,
/// `moved`, `free`); the round-off margin of the skip test.
fn begin_projection(pos: &[[f32; 3]], surfaces: usize, first: bool, ws: &mut ContactWorkspace) -> f32 {
    let (n, start) = (pos.len(), &ws.start);
    if first {
        ws.cur.clear();
        ws.cur.extend_from_slice(start);
    }
    ws.delta.clear();
    ws.delta.resize(n, [0.0; 3]);
    ws.imp.clear();
    ws.imp.resize(n, [0.0; 3]);
    ws.prev.clear();
    ws.prev.resize(n, [0.0; 3]);
    ws.applied.clear();
    // A constraint found apart by `gap` stays apart while its particles move less than `gap` in
    // all (the distance of two segments changes by at most the sum of their ends' displacements):
    // it is skipped, unchanged, until then, in this projection and the later passes' (`cur`,
    // `moved` and `free` carry over, the motion from one pass's last positions to the next's
    // first counted in `moved`). Half the gap, less the f32 round-off of distances at the
    // coordinates' scale, is the margin taken.
    let scale = pos
        .iter()
        .chain(start.iter())
        .flatten()
        .fold(0.0f32, |m, x| m.max(x.abs()));
    if first {
        ws.moved.clear();
        ws.moved.resize(n, 0.0);
        ws.free.clear();
        ws.free.resize(ws.quads.len() + surfaces, 0.0);
    }
    64.0 * f32::EPSILON * scale
}

/// Particle–surface pairs that may touch during the step: the distance at the end of the step,
/// less the distance travelled, is within `r + reach` (in particle then surface order).
fn surface_candidates(
    pos: &[[f32; 3]],
    start: &[[f32; 3]],
    radius: &[f32],
    env: &FiberEnvironment,
    reach: f32,
) -> Vec<(u32, Surface)> {
    let chunks: Vec<Vec<(u32, Surface)>> = (0..pos.len().div_ceil(PARTICLE_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            for i in c * PARTICLE_CHUNK..((c + 1) * PARTICLE_CHUNK).min(pos.len()) {
                let (x, moved) = (pos[i], super::dist(pos[i], start[i]));
                let near = radius[i] + reach + moved;
                for axis in 0..3 {
                    if env.periodic[axis] {
                        continue;
                    }
                    if x[axis] < near {
                        out.push((i as u32, Surface::Wall { axis, upper: false }));
                    }
                    if env.extent[axis] - x[axis] < near {
                        out.push((i as u32, Surface::Wall { axis, upper: true }));
                    }
                }
                for (k, o) in env.obstacles.iter().enumerate() {
                    if o.signed_distance(x) < near {
                        out.push((i as u32, Surface::Obstacle(k)));
                    }
                }
            }
            out
        })
        .collect();
    chunks.concat()
}

/// Largest overlap of the capsule pairs and particle–surface pairs at positions `x`.
fn max_penetration(
    x: &[[f32; 3]],
    radius: &[f32],
    segs: &[Segment],
    pairs: &[(u32, u32)],
    surfaces: &[(u32, Surface)],
    env: &FiberEnvironment,
) -> f32 {
    let mut m = 0.0f32;
    for &(i, j) in pairs {
        let ([a, b], [c, d]) = (segs[i as usize].ends, segs[j as usize].ends);
        let (s, t) = capsule::closest_parameters(x[a], x[b], x[c], x[d]);
        let dist = super::dist(capsule::lerp(x[a], x[b], s), capsule::lerp(x[c], x[d], t));
        m = m.max(radius[a] + radius[c] - dist);
    }
    for &(i, s) in surfaces {
        let i = i as usize;
        let d = match s {
            Surface::Wall { axis, upper: false } => x[i][axis],
            Surface::Wall { axis, upper: true } => env.extent[axis] - x[i][axis],
            Surface::Obstacle(k) => env.obstacles[k].signed_distance(x[i]),
        };
        m = m.max(radius[i] - d);
    }
    m
}
