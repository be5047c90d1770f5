//! Massless tracer markers carried by the flow, to show it.
//!
//! Each tracer follows `dx/dt = u(x)`, `u` interpolated trilinearly from the MAC faces
//! ([`crate::grid::sample_velocity`]), with an explicit Runge–Kutta step ([`TracerIntegrator`]):
//! RK2 is the midpoint rule, RK3 is Ralston's third-order method (Ralston 1962:
//! `k₂ = u(x + ½dt·k₁)`, `k₃ = u(x + ¾dt·k₂)`, `x⁺ = x + dt(2k₁ + 3k₂ + 4k₃)/9`).
//! On a periodic axis positions wrap; a tracer that leaves the domain through a non-periodic face
//! or ends in a solid cell is respawned ([`TracerSource`]): on an inflow face (chosen with
//! probability ∝ its volume flux, at a random depth up to `speed·dt` inside, as if injected
//! continuously) or, without inflow, at a random point of a fluid cell. The count never changes.
//!
//! Randomness is counter-based and deterministic for any thread count: the `k`-th respawn of the
//! whole run (tracers lost in one step are numbered in index order) draws from the ChaCha8 stream
//! `k` of a generator seeded with `seed`, so no two respawns share random numbers.
//! `speeds[i]` is the mean speed over the last step `|x⁺ − x|/dt` (m/s), or the local flow speed
//! right after a respawn.
//!
//! Performance: every [`TracerParams::sort_every`] steps the tracers are reordered by cell
//! (a stable sort, deterministic), so that consecutive tracers read neighbouring faces; `ids[i]`
//! is the original index of the tracer now in slot `i`, for code that follows individual markers.
//! Velocity sampling is fused ([`crate::grid::sample_velocity`]): the six axis coordinates (face and
//! cell-centre along each axis) are computed once for the three components.

// Index loops over the three components read like the equations they implement.
#![allow(clippy::needless_range_loop)]

use crate::grid::{Boundary, CellFlags, DomainBoundaries, Face, InflowProfile, MacVelocity};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Time integrator of the tracers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum TracerIntegrator {
    /// Midpoint rule, 2 velocity samples per step.
    Rk2,
    /// Ralston's RK3, 3 samples per step.
    #[default]
    Rk3,
}

/// Where tracers reappear after leaving.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum TracerSource {
    /// On inflow faces when there are any, else at random fluid points.
    #[default]
    Auto,
    /// At random points of fluid cells.
    Interior,
    /// Uniformly in the box `[min, max]` (m) (points in solid cells are redrawn).
    Region {
        /// Lower corner (m).
        min: [f32; 3],
        /// Upper corner (m).
        max: [f32; 3],
    },
}

/// Tracer parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TracerParams {
    /// Number of tracers. Default 0 (none). Changing it (or `seed`) reseeds all tracers.
    pub count: usize,
    /// RNG seed. Default 1.
    pub seed: u64,
    /// Default RK3.
    pub integrator: TracerIntegrator,
    /// Default `Auto`.
    pub source: TracerSource,
    /// Reorder the tracers by cell every this many steps (0 = never). Default 16.
    pub sort_every: u32,
}

impl Default for TracerParams {
    fn default() -> Self {
        Self {
            count: 0,
            seed: 1,
            integrator: TracerIntegrator::Rk3,
            source: TracerSource::Auto,
            sort_every: 16,
        }
    }
}

/// The markers: positions (m, `(n, 3)` float32) and speeds (m/s, `(n,)`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TracerSet {
    /// Positions (m).
    pub pos: Vec<[f32; 3]>,
    /// Speeds over the last step (m/s).
    pub speed: Vec<f32>,
    /// Original index of the tracer in each slot (slots are reordered for cache locality).
    pub ids: Vec<u32>,
    /// The seed the set was made with.
    pub seed: u64,
    /// Respawns over the whole run (also the next respawn's RNG stream).
    pub total_respawns: u64,
    /// Steps taken (drives the periodic reordering).
    pub steps: u64,
}

/// The world the tracers move in.
#[derive(Clone, Copy, Debug)]
pub struct TracerDomain<'a> {
    /// Solid cells (markers there respawn).
    pub flags: &'a CellFlags,
    /// The domain's boundaries (wrap on periodic axes).
    pub bc: &'a DomainBoundaries,
}

impl TracerDomain<'_> {
    fn periodic(&self) -> [bool; 3] {
        self.bc.periodic_axes()
    }
    /// Whether `x` is outside the domain on a non-periodic axis or in a solid cell (after
    /// wrapping periodic axes).
    #[inline]
    pub fn is_lost(&self, x: [f32; 3]) -> bool {
        let d = self.flags.dims;
        let mut c = [0usize; 3];
        for a in 0..3 {
            let g = x[a] / d.dx;
            if !(g >= 0.0 && g <= d.n[a] as f32) {
                return true;
            }
            c[a] = (g as usize).min(d.n[a] - 1);
        }
        self.flags.is_solid(c[0], c[1], c[2])
    }
}

fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

fn random_fluid_point(rng: &mut ChaCha8Rng, dom: &TracerDomain, lo: [f32; 3], hi: [f32; 3]) -> [f32; 3] {
    let mut p = lo;
    for _ in 0..64 {
        p = [
            rng.gen_range(lo[0]..hi[0]),
            rng.gen_range(lo[1]..hi[1]),
            rng.gen_range(lo[2]..hi[2]),
        ];
        if !dom.is_lost(p) {
            return p;
        }
    }
    p
}

/// A point on an inflow face, or `None` when there is no inflow.
fn inflow_point(rng: &mut ChaCha8Rng, dom: &TracerDomain, dt: f32) -> Option<[f32; 3]> {
    let d = dom.flags.dims;
    let ext = d.extent();
    let mut faces: Vec<(Face, f32)> = Vec::new();
    for f in Face::ALL {
        if let Boundary::Inflow { speed, profile } = dom.bc.get(f) {
            let (a1, a2) = ((f.axis() + 1) % 3, (f.axis() + 2) % 3);
            let area = match profile {
                InflowProfile::Uniform => ext[a1] * ext[a2],
                InflowProfile::Parabolic => ext[a1] * ext[a2] * 4.0 / 9.0,
                InflowProfile::Disk { radius, .. } => std::f32::consts::PI * radius * radius,
            };
            let w = area * speed.abs();
            if w > 0.0 {
                faces.push((f, w));
            }
        }
    }
    if faces.is_empty() {
        return None;
    }
    let total: f32 = faces.iter().map(|x| x.1).sum();
    let mut pick = rng.gen_range(0.0..total);
    let mut face = faces[faces.len() - 1].0;
    for &(f, w) in &faces {
        if pick < w {
            face = f;
            break;
        }
        pick -= w;
    }
    let axis = face.axis();
    let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
    let Boundary::Inflow { speed, profile } = dom.bc.get(face) else {
        return None;
    };
    for _ in 0..64 {
        let mut p = [0.0f32; 3];
        match profile {
            InflowProfile::Disk { center, radius } => {
                let r = radius * rng.gen::<f32>().sqrt();
                let th = rng.gen_range(0.0..std::f32::consts::TAU);
                p[a1] = center[a1] + r * th.cos();
                p[a2] = center[a2] + r * th.sin();
            }
            _ => {
                p[a1] = rng.gen_range(0.0..ext[a1]);
                p[a2] = rng.gen_range(0.0..ext[a2]);
            }
        }
        if let InflowProfile::Parabolic = profile {
            let s = p[a1] / ext[a1];
            let t = p[a2] / ext[a2];
            if rng.gen::<f32>() > 16.0 * s * (1.0 - s) * t * (1.0 - t) {
                continue;
            }
        }
        let depth = (rng.gen::<f32>() * speed.abs() * dt).clamp(1e-6 * d.dx, d.dx);
        p[axis] = if face.side() == 0 { depth } else { ext[axis] - depth };
        if !dom.is_lost(p) {
            return Some(p);
        }
    }
    None
}

fn respawn_point(seed: u64, stream: u64, source: &TracerSource, dom: &TracerDomain, dt: f32) -> [f32; 3] {
    let mut rng = rng_for(seed, stream);
    let ext = dom.flags.dims.extent();
    match source {
        TracerSource::Region { min, max } => random_fluid_point(&mut rng, dom, *min, *max),
        TracerSource::Interior => random_fluid_point(&mut rng, dom, [0.0; 3], ext),
        TracerSource::Auto => {
            inflow_point(&mut rng, dom, dt).unwrap_or_else(|| random_fluid_point(&mut rng, dom, [0.0; 3], ext))
        }
    }
}

impl TracerSet {
    /// `count` tracers at random points of fluid cells (or of `Region` for that source).
    pub fn seeded(count: usize, seed: u64, source: &TracerSource, dom: &TracerDomain) -> Self {
        let ext = dom.flags.dims.extent();
        let (lo, hi) = match source {
            TracerSource::Region { min, max } => (*min, *max),
            _ => ([0.0; 3], ext),
        };
        let pos: Vec<[f32; 3]> = (0..count)
            .into_par_iter()
            .map(|i| random_fluid_point(&mut rng_for(seed ^ 0x9e37_79b9_7f4a_7c15, i as u64), dom, lo, hi))
            .collect();
        Self {
            speed: vec![0.0; count],
            ids: (0..count as u32).collect(),
            pos,
            seed,
            total_respawns: 0,
            steps: 0,
        }
    }
    /// Number of markers.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// Positions (m), `(n, 3)`.
    pub fn positions(&self) -> &[[f32; 3]] {
        &self.pos
    }
    /// Speeds (m/s), `(n,)`.
    pub fn speeds(&self) -> &[f32] {
        &self.speed
    }
}

use crate::grid::{sample_velocity, VelocitySampler};

#[inline]
fn axpy(x: [f32; 3], h: f32, k: [f32; 3]) -> [f32; 3] {
    [x[0] + h * k[0], x[1] + h * k[1], x[2] + h * k[2]]
}

/// One Runge–Kutta step of a point through the sampled velocity (no wrapping, no respawn).
#[inline]
pub fn rk_step(vel: &VelocitySampler, x: [f32; 3], dt: f32, method: TracerIntegrator) -> [f32; 3] {
    let k1 = vel.sample(x);
    match method {
        TracerIntegrator::Rk2 => {
            let k2 = vel.sample(axpy(x, 0.5 * dt, k1));
            axpy(x, dt, k2)
        }
        TracerIntegrator::Rk3 => {
            let k2 = vel.sample(axpy(x, 0.5 * dt, k1));
            let k3 = vel.sample(axpy(x, 0.75 * dt, k2));
            let h = dt / 9.0;
            [
                x[0] + h * (2.0 * k1[0] + 3.0 * k2[0] + 4.0 * k3[0]),
                x[1] + h * (2.0 * k1[1] + 3.0 * k2[1] + 4.0 * k3[1]),
                x[2] + h * (2.0 * k1[2] + 3.0 * k2[2] + 4.0 * k3[2]),
            ]
        }
    }
}

/// [`rk_step`] for eight points at once (the same values, bitwise: [`VelocitySampler::sample8`]).
#[inline]
pub fn rk_step8(vel: &VelocitySampler, x: &[[f32; 3]; 8], dt: f32, method: TracerIntegrator) -> [[f32; 3]; 8] {
    let k1 = vel.sample8(x);
    let x2: [[f32; 3]; 8] = std::array::from_fn(|q| axpy(x[q], 0.5 * dt, k1[q]));
    let k2 = vel.sample8(&x2);
    match method {
        TracerIntegrator::Rk2 => std::array::from_fn(|q| axpy(x[q], dt, k2[q])),
        TracerIntegrator::Rk3 => {
            let x3: [[f32; 3]; 8] = std::array::from_fn(|q| axpy(x[q], 0.75 * dt, k2[q]));
            let k3 = vel.sample8(&x3);
            let h = dt / 9.0;
            std::array::from_fn(|q| {
                let (x, k1, k2, k3) = (x[q], k1[q], k2[q], k3[q]);
                [
                    x[0] + h * (2.0 * k1[0] + 3.0 * k2[0] + 4.0 * k3[0]),
                    x[1] + h * (2.0 * k1[1] + 3.0 * k2[1] + 4.0 * k3[1]),
                    x[2] + h * (2.0 * k1[2] + 3.0 * k2[2] + 4.0 * k3[2]),
                ]
            })
        }
    }
}

/// The `tracers` stage: (re)seed when the count or seed changed, advance every tracer by `dt`,
/// respawn the lost ones, and reorder by cell every `sort_every` steps. Returns how many were
/// respawned.
pub fn advance(
    set: &mut TracerSet,
    params: &TracerParams,
    vel: &MacVelocity,
    flags: &CellFlags,
    bc: &DomainBoundaries,
    dt: f32,
) -> usize {
    let dom = TracerDomain { flags, bc };
    let n = set.pos.len();
    if n != params.count || set.seed != params.seed || set.speed.len() != n || set.ids.len() != n {
        *set = TracerSet::seeded(params.count, params.seed, &params.source, &dom);
        // Random seeding scatters consecutive tracers over the whole grid; in cell order they
        // read neighbouring faces (2–3× faster per step than the seeded order at 64³).
        if params.sort_every > 0 {
            sort_by_cell(set, flags);
        }
    }
    let periodic = dom.periodic();
    let sampler = VelocitySampler::new(vel, periodic);
    let ext = flags.dims.extent();
    const CHUNK: usize = 2048;
    // 1. Move every tracer; mark the lost ones with a NaN speed.
    let lost_per_chunk: Vec<usize> = set
        .pos
        .par_chunks_mut(CHUNK)
        .zip(set.speed.par_chunks_mut(CHUNK))
        .map(|(ps, ss)| {
            let mut lost = 0usize;
            // Moved positions, eight at a time (the tail one by one).
            let mut moved = [[0.0f32; 3]; CHUNK];
            let n8 = ps.len() / 8 * 8;
            for (q, block) in ps[..n8].chunks_exact(8).enumerate() {
                let block: &[[f32; 3]; 8] = block.try_into().expect("chunks of 8");
                moved[8 * q..8 * q + 8].copy_from_slice(&rk_step8(&sampler, block, dt, params.integrator));
            }
            for q in n8..ps.len() {
                moved[q] = rk_step(&sampler, ps[q], dt, params.integrator);
            }
            for ((p, s), &x1) in ps.iter_mut().zip(ss.iter_mut()).zip(&moved) {
                let x0 = *p;
                let mut x = x1;
                let dist2: f32 = (0..3).map(|a| (x[a] - x0[a]) * (x[a] - x0[a])).sum();
                for a in 0..3 {
                    if periodic[a] {
                        x[a] = x[a].rem_euclid(ext[a]);
                        if x[a] >= ext[a] {
                            x[a] = 0.0;
                        }
                    }
                }
                if dom.is_lost(x) || x.iter().any(|e| !e.is_finite()) {
                    *s = f32::NAN;
                    lost += 1;
                } else {
                    *s = if dt > 0.0 { dist2.sqrt() / dt } else { 0.0 };
                }
                *p = x;
            }
            lost
        })
        .collect();
    // 2. Respawn: the k-th lost tracer of this step (index order) uses stream total + k.
    let respawned: usize = lost_per_chunk.iter().sum();
    if respawned > 0 {
        let mut first = Vec::with_capacity(lost_per_chunk.len());
        let mut acc = set.total_respawns;
        for &l in &lost_per_chunk {
            first.push(acc);
            acc += l as u64;
        }
        let seed = set.seed;
        set.pos
            .par_chunks_mut(CHUNK)
            .zip(set.speed.par_chunks_mut(CHUNK))
            .zip(first.par_iter())
            .for_each(|((ps, ss), &start)| {
                let mut k = start;
                for (p, s) in ps.iter_mut().zip(ss.iter_mut()) {
                    if s.is_nan() {
                        *p = respawn_point(seed, k, &params.source, &dom, dt);
                        let u = sample_velocity(vel, *p, periodic);
                        *s = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                        k += 1;
                    }
                }
            });
        set.total_respawns = acc;
    }
    set.steps += 1;
    // 3. Reorder by cell for locality.
    if params.sort_every > 0 && set.steps.is_multiple_of(params.sort_every as u64) {
        sort_by_cell(set, flags);
    }
    respawned
}

/// Stable reorder of the tracers by the flat index of their cell.
pub fn sort_by_cell(set: &mut TracerSet, flags: &CellFlags) {
    let d = flags.dims;
    let inv = 1.0 / d.dx;
    let key = |p: [f32; 3]| -> u32 {
        let c = [0, 1, 2].map(|a| ((p[a] * inv).max(0.0) as usize).min(d.n[a] - 1));
        d.cell(c[0], c[1], c[2]) as u32
    };
    let mut order: Vec<(u32, u32)> = set
        .pos
        .par_iter()
        .enumerate()
        .map(|(i, &p)| (key(p), i as u32))
        .collect();
    order.par_sort_unstable();
    set.pos = order.par_iter().map(|&(_, i)| set.pos[i as usize]).collect();
    set.speed = order.par_iter().map(|&(_, i)| set.speed[i as usize]).collect();
    set.ids = order.par_iter().map(|&(_, i)| set.ids[i as usize]).collect();
}
