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
//! of the candidates in contact, and the later sweeps cost in proportion to them.

use super::response::Surface;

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
