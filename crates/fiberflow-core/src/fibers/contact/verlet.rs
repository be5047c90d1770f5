//! A candidate list kept across steps: Verlet's neighbour list (Verlet 1967, "Computer
//! 'experiments' on classical fluids"), for boxes instead of spheres, giving exactly the pairs of
//! the grid broad phase ([`super::broad_phase`]) each step at the cost of one box test per listed
//! pair.
//!
//! The list holds the pairs whose boxes, each grown by `skin / 2` on every side, overlapped when it
//! was built. Along an axis, let `m₁` be the largest distance any box's lower face has moved down
//! since then and `m₂` the largest any upper face has moved up. Two boxes overlapping now,
//! `lo_P ≤ hi_Q`, had `lo⁰_P − m₁ ≤ lo_P ≤ hi_Q ≤ hi⁰_Q + m₂`, so while `m₁ + m₂ ≤ skin` on every
//! axis they are in the list: a common translation of all boxes (a tangle falling as a whole)
//! costs nothing, only their relative motion counts. Each step the list's pairs are tested on the
//! current boxes and ordered as the grid orders them, so the pairs, and every result of the
//! contact stage, are those of a broad phase every step, bitwise; when the condition fails, or the
//! segments change, the list is built again from the grid. Where the relative motion would outrun
//! the skin within three steps (a tangle flying apart), the list is rebuilt every step and kept
//! without a skin for the next eight builds at least: the grid's pairs are then used as they are.

use super::broad_phase::{pairs_in_chunks, Aabb, BroadPhase};

/// The list and the boxes it was built from; scratch, never serialized.
#[derive(Clone, Debug, Default)]
pub struct VerletList {
    /// The boxes at the build, not grown.
    built: Vec<Aabb>,
    skin: f32,
    /// The skin asked for, and the steps since the build.
    wanted: f32,
    age: usize,
    /// Builds left without a skin.
    plain: u32,
    /// CSR by first box: the listed partners `j > i` of `i` are `partners[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    partners: Vec<u32>,
    keys: Vec<u32>,
    valid: bool,
    /// Builds so far (for the benchmark and the tests).
    pub builds: usize,
}

impl VerletList {
    /// Forget the list (the segments changed).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// The pairs of [`BroadPhase::pairs`] for `boxes` and `keep` (which must depend on the
    /// segments alone: call [`Self::invalidate`] when they change), from the list, which is
    /// built again with `broad` when the boxes moved too far relative to each other (see the
    /// module doc).
    pub fn pairs(
        &mut self,
        broad: &mut BroadPhase,
        boxes: &[Aabb],
        skin: f32,
        keep: impl Fn(usize, usize) -> bool + Sync,
    ) -> Vec<(u32, u32)> {
        let n = boxes.len();
        if !(self.valid && self.built.len() == n && self.wanted == skin) {
            self.wanted = skin;
            return self.build(broad, boxes, skin, keep);
        }
        self.age += 1;
        let (drift, tol) = self.drift(boxes);
        if !(drift <= self.skin - tol) {
            // Relative motion that would outrun the skin within three steps rebuilds every
            // step: then the list is the grid's pairs alone, without a skin, for the next
            // eight builds at least.
            let rate = drift / self.age as f32;
            if self.skin > 0.0 && self.age < 3 {
                self.plain = 8;
            }
            self.plain = self.plain.saturating_sub(1);
            let skin = if 3.0 * rate <= skin && self.plain == 0 {
                skin
            } else {
                0.0
            };
            return self.build(broad, boxes, skin, keep);
        }
        self.listed_pairs(boxes)
    }

    /// The listed pairs that overlap on `boxes`, in the grid's order.
    fn listed_pairs(&mut self, boxes: &[Aabb]) -> Vec<(u32, u32)> {
        let n = boxes.len();
        BroadPhase::keys(boxes, &mut self.keys);
        let (start, partners, keys) = (&self.start, &self.partners, &self.keys);
        pairs_in_chunks(n, |i, mine| {
            let bi = &boxes[i];
            for &j in &partners[start[i] as usize..start[i + 1] as usize] {
                if bi.overlaps(&boxes[j as usize]) {
                    mine.push((keys[j as usize], j));
                }
            }
        })
    }

    /// The largest `m₁ + m₂` over the axes since the build, and the margin for the f32
    /// round-off at the coordinates' scale.
    fn drift(&self, boxes: &[Aabb]) -> (f32, f32) {
        let fold = |(down, up, scale): ([f32; 3], [f32; 3], f32), (b, o): (&Aabb, &Aabb)| {
            let down: [f32; 3] = std::array::from_fn(|a| down[a].max(o.lo[a] - b.lo[a]));
            let up: [f32; 3] = std::array::from_fn(|a| up[a].max(b.hi[a] - o.hi[a]));
            let s = (0..3).fold(scale, |m, a| m.max(b.lo[a].abs()).max(b.hi[a].abs()));
            (down, up, s)
        };
        let (down, up, scale) = boxes
            .iter()
            .zip(&self.built)
            .fold(([f32::NEG_INFINITY; 3], [f32::NEG_INFINITY; 3], 0.0), fold);
        let drift = (0..3).map(|a| down[a] + up[a]).fold(f32::NEG_INFINITY, f32::max);
        (drift, 64.0 * f32::EPSILON * scale)
    }

    /// Build the list with `skin` (0: no list kept, the grid's pairs are the answer) and
    /// return this step's pairs.
    fn build(
        &mut self,
        broad: &mut BroadPhase,
        boxes: &[Aabb],
        skin: f32,
        keep: impl Fn(usize, usize) -> bool + Sync,
    ) -> Vec<(u32, u32)> {
        self.built.clear();
        self.built.extend_from_slice(boxes);
        self.skin = skin;
        self.valid = true;
        self.age = 0;
        self.builds += 1;
        if skin == 0.0 {
            return broad.pairs(boxes, keep);
        }
        let h = 0.5 * skin;
        let grown: Vec<Aabb> = boxes
            .iter()
            .map(|b| Aabb {
                lo: b.lo.map(|x| x - h),
                hi: b.hi.map(|x| x + h),
            })
            .collect();
        let pairs = broad.pairs(&grown, &keep);
        let n = boxes.len();
        self.start.clear();
        self.start.resize(n + 1, 0);
        for &(i, _) in &pairs {
            self.start[i as usize + 1] += 1;
        }
        for i in 0..n {
            self.start[i + 1] += self.start[i];
        }
        // The grid lists each box's partners together, in increasing first index.
        self.partners.clear();
        self.partners.extend(pairs.iter().map(|&(_, j)| j));
        self.listed_pairs(boxes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random cloud of small boxes, as the broad phase's own test.
    fn cloud(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = seed;
        let mut r = move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let c = [r(), r(), r()];
                let h = 0.01 + 0.02 * r();
                Aabb {
                    lo: c.map(|x| x - h),
                    hi: c.map(|x| x + h),
                }
            })
            .collect()
    }

    #[test]
    fn list_gives_the_grid_pairs_every_step_and_is_reused_while_the_relative_motion_is_small() {
        let keep = |i: usize, j: usize| !(i + j).is_multiple_of(7);
        let base = cloud(3000, 99);
        let mut wobble = cloud(3000, 7);
        let (mut list, mut grid, mut direct) = (VerletList::default(), BroadPhase::default(), BroadPhase::default());
        let skin = 0.01;
        for step in 0..12 {
            // A common fall of 2 cm per step (costs nothing) plus a relative motion of up to
            // 1.2 mm per step in each face (the skin holds for about four steps).
            let fall = -0.02 * step as f32;
            let boxes: Vec<Aabb> = base
                .iter()
                .zip(&wobble)
                .map(|(b, w)| {
                    let d: [f32; 3] = std::array::from_fn(|a| 0.0012 * step as f32 * (w.lo[a] - 0.5));
                    let shift = |x: [f32; 3]| [x[0] + d[0], x[1] + d[1] + fall, x[2] + d[2]];
                    Aabb {
                        lo: shift(b.lo),
                        hi: shift(b.hi),
                    }
                })
                .collect();
            let want = direct.pairs(&boxes, keep);
            assert!(want.len() > 1000);
            assert_eq!(list.pairs(&mut grid, &boxes, skin, keep), want, "step {step}");
            if step == 6 {
                wobble = cloud(3000, 8);
            }
        }
        assert!(
            list.builds >= 2 && list.builds <= 5,
            "{} builds in 12 steps",
            list.builds
        );
    }
}
