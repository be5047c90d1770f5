//! The projection's Gauss–Seidel sweeps, visiting only the constraints whose outcome can change.
//!
//! A constraint's projection reads only the positions of its particles (and, when in contact, its
//! friction budget and compliances). One found apart in a sweep, whose particles nobody moves
//! afterwards, is found apart again, unchanged, in the next: a sweep after the first therefore
//! visits the constraints in contact in the sweep before and those with a particle moved since
//! their last visit (by a correction, or between two passes by the response), in the same
//! increasing order as a full sweep (a constraint whose particle is moved by one earlier in the
//! sweep is visited later in the same sweep). Every other constraint would do nothing, so the
//! result is that of full sweeps, bitwise. In a dense tangle the first sweep finds a few percent
//! of the candidates in contact, and the later sweeps cost in proportion to them. With several
//! substeps (fast relative motion) most candidates move in every sweep, and [`full_sweep`] visits
//! them all in the same order without that bookkeeping.

use super::response::{project_pair, project_surface, Particles, Surface, Touch};
use crate::grid::Obstacle;

/// Which constraints each particle belongs to, and the constraints due in the coming sweep.
#[derive(Clone, Debug, Default)]
pub(super) struct Sweeps {
    /// CSR by particle: the constraints of particle `i` are `ids[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    ids: Vec<u32>,
    /// Bit sets over the constraints: due in the current sweep, and in the next.
    now: Vec<u64>,
    next: Vec<u64>,
    /// The particles the last visited constraint moved.
    moved: Vec<u32>,
    /// The particles moved in the current sweep, each once (`seen[i]` is the sweep's stamp).
    dirty: Vec<u32>,
    seen: Vec<u32>,
    stamp: u32,
}

impl Sweeps {
    /// Index the constraints (capsule pairs `quads`, then `surfaces`) of `n` particles for one
    /// step.
    pub fn index(&mut self, n: usize, quads: &[[u32; 4]], surfaces: &[(u32, Surface)]) {
        let total = quads.len() + surfaces.len();
        let particles = || {
            let pair = quads.iter().enumerate().flat_map(|(id, q)| q.map(|i| (i, id as u32)));
            pair.chain(
                surfaces
                    .iter()
                    .enumerate()
                    .map(|(k, s)| (s.0, (quads.len() + k) as u32)),
            )
        };
        self.start.clear();
        self.start.resize(n + 1, 0);
        for (i, _) in particles() {
            self.start[i as usize + 1] += 1;
        }
        for i in 0..n {
            self.start[i + 1] += self.start[i];
        }
        self.ids.clear();
        self.ids.resize(self.start[n] as usize, 0);
        let mut fill = self.start[..n].to_vec();
        for (i, id) in particles() {
            self.ids[fill[i as usize] as usize] = id;
            fill[i as usize] += 1;
        }
        let words = total.div_ceil(64);
        self.now.clear();
        self.now.resize(words, 0);
        self.next.clear();
        self.next.resize(words, 0);
        self.seen.clear();
        self.seen.resize(n, 0);
        self.stamp = 0;
        self.moved.clear();
        self.dirty.clear();
    }

    /// One sweep over `total` constraints: all of them in order when `full` (a substep's first
    /// sweep), else those due (see the module doc); `list_next`: the next sweep may take only the
    /// due ones, so they are listed. `visit(id, moved)` projects constraint `id`, appends the
    /// particles it moved to `moved` and returns 1 when it is in contact, else 0. Returns the
    /// contacts found.
    pub fn sweep(
        &mut self,
        full: bool,
        list_next: bool,
        total: usize,
        mut visit: impl FnMut(usize, &mut Vec<u32>) -> u32,
    ) -> u32 {
        self.stamp += 1;
        std::mem::swap(&mut self.now, &mut self.next);
        self.next.fill(0);
        let mut count = 0;
        if full {
            for id in 0..total {
                count += self.visit_one(id, false, list_next, &mut visit);
            }
        } else {
            // In increasing order; a visit may add constraints after it.
            let mut w = 0;
            while w < self.now.len() {
                let bits = self.now[w];
                if bits == 0 {
                    w += 1;
                    continue;
                }
                let b = bits.trailing_zeros() as usize;
                self.now[w] &= !(1u64 << b);
                count += self.visit_one(64 * w + b, true, list_next, &mut visit);
            }
        }
        // The constraints of every particle moved in this sweep are due in the next.
        if list_next {
            for d in 0..self.dirty.len() {
                self.touch(self.dirty[d] as usize);
            }
        }
        self.dirty.clear();
        count
    }

    /// Visit `id`; the constraints of a particle it moves first in this sweep come after it in
    /// this sweep (queued when `queue`, else reached in order) and all in the next.
    #[inline]
    fn visit_one(
        &mut self,
        id: usize,
        queue: bool,
        list_next: bool,
        visit: &mut impl FnMut(usize, &mut Vec<u32>) -> u32,
    ) -> u32 {
        let c = visit(id, &mut self.moved);
        if c > 0 && list_next {
            self.next[id / 64] |= 1u64 << (id % 64);
        }
        let stamp = self.stamp;
        for m in 0..self.moved.len() {
            let i = self.moved[m] as usize;
            if self.seen[i] == stamp {
                continue;
            }
            self.seen[i] = stamp;
            self.dirty.push(i as u32);
            if !queue {
                continue;
            }
            for k in self.start[i] as usize..self.start[i + 1] as usize {
                let other = self.ids[k] as usize;
                if other > id {
                    self.now[other / 64] |= 1u64 << (other % 64);
                }
            }
        }
        self.moved.clear();
        c
    }

    /// Particle `i` moved between two sweeps: its constraints are due in the next.
    pub fn touch(&mut self, i: usize) {
        for k in self.start[i] as usize..self.start[i + 1] as usize {
            let id = self.ids[k] as usize;
            self.next[id / 64] |= 1u64 << (id % 64);
        }
    }
}

/// The outcome of a constraint's visit: 1 in contact, else 0, with its skip bound `free` set (a
/// constraint apart by `gap` is skipped until its particles' summed path `moved` has grown by half
/// the gap less the round-off margin `tol`).
#[inline]
pub(super) fn record(touch: Touch, free: &mut f32, moved: f32, tol: f32) -> u32 {
    match touch {
        Touch::Contact => 1,
        Touch::Apart(gap) => {
            *free = if gap > tol { moved + 0.5 * (gap - tol) } else { 0.0 };
            0
        }
    }
}

/// The surfaces a particle can touch: the domain's extent and obstacles, the friction of each
/// surface, the contact margin.
pub(super) struct Walls<'a, F: Fn(Surface) -> f32> {
    pub extent: [f32; 3],
    pub obstacles: &'a [Obstacle],
    pub mu_of: F,
    pub thickness: f32,
}

/// One full Gauss–Seidel sweep over the capsule pairs `quads` then the particle–surface pairs,
/// each skipped while its particles have not moved past its bound in `free` (see [`record`]).
/// Returns the constraints in contact.
pub(super) fn full_sweep<F: Fn(Surface) -> f32>(
    p: &mut Particles,
    quads: &[[u32; 4]],
    surfaces: &[(u32, Surface)],
    free: &mut [f32],
    tol: f32,
    walls: &Walls<F>,
) -> u32 {
    let th = walls.thickness;
    let mut count = 0;
    for (id, q) in quads.iter().enumerate() {
        let q = q.map(|x| x as usize);
        let moved = p.moved[q[0]] + p.moved[q[1]] + p.moved[q[2]] + p.moved[q[3]];
        if moved < free[id] {
            continue;
        }
        let touch = project_pair(p, id, [q[0], q[1]], [q[2], q[3]], th);
        count += record(touch, &mut free[id], moved, tol);
    }
    for (k, &(i, s)) in surfaces.iter().enumerate() {
        let (id, mu, i) = (quads.len() + k, (walls.mu_of)(s), i as usize);
        let moved = p.moved[i];
        if moved < free[id] {
            continue;
        }
        let touch = project_surface(p, id, i, s, walls.extent, walls.obstacles, mu, th);
        count += record(touch, &mut free[id], moved, tol);
    }
    count
}
