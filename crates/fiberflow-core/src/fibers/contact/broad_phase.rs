//! Broad phase: candidate capsule pairs from uniform grids, O(n) in the number of segments.
//!
//! Each capsule is bounded by an axis-aligned box (its swept motion over the step, inflated by its
//! contact radius and a slack). Boxes no larger than twice the mean box are binned once, by their
//! centre, on a grid of that cell size (a stable counting sort over a dense grid covering the
//! centres; the cell is enlarged when that grid would exceed 8 cells per capsule), so two
//! overlapping ones have their centres in the same or neighbouring cells, and each looks at the 27
//! cells around its own for partners of a higher index, reading a copy of the boxes kept in cell
//! order. The few larger boxes (fast particles) are binned the same way on a grid of the largest
//! box's size, so that they do not coarsen the grid for all. Each capsule's partners are listed
//! in a fixed order (by their cell on that coarse grid, then index), capsules are processed in
//! fixed chunks in parallel and the chunks' pairs concatenated in order, so the list is identical
//! for any thread count.

use rayon::prelude::*;

/// An axis-aligned box `[lo, hi]` (m).
#[derive(Clone, Copy, Debug)]
pub struct Aabb {
    /// Lower corner (m).
    pub lo: [f32; 3],
    /// Upper corner (m).
    pub hi: [f32; 3],
}

impl Aabb {
    #[inline]
    pub(super) fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|a| self.lo[a] <= o.hi[a] && o.lo[a] <= self.hi[a])
    }
    /// The largest edge (m).
    #[inline]
    fn extent(&self) -> f32 {
        (0..3).map(|a| self.hi[a] - self.lo[a]).fold(0.0, f32::max)
    }
    #[inline]
    fn centre(&self) -> [f32; 3] {
        [
            0.5 * (self.lo[0] + self.hi[0]),
            0.5 * (self.lo[1] + self.hi[1]),
            0.5 * (self.lo[2] + self.hi[2]),
        ]
    }
}

/// Reusable scratch of the grids.
#[derive(Clone, Debug, Default)]
pub struct BroadPhase {
    coarse: Vec<u32>,
    fine: Vec<u32>,
    is_large: Vec<bool>,
    small: Sorted,
    small_boxes: Vec<Aabb>,
    all: Sorted,
    large: Sorted,
}

/// Box indices sorted by cell (increasing index within a cell): cell `c` holds
/// `sorted[start[c]..start[c + 1]]`.
#[derive(Clone, Debug, Default)]
struct Sorted {
    start: Vec<u32>,
    sorted: Vec<u32>,
}

impl Sorted {
    /// Counting sort of the boxes `i` with `take(i)` by `cell[i]`, over `cells` cells.
    fn build(&mut self, cell: &[u32], cells: usize, take: impl Fn(usize) -> bool) {
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for (i, &c) in cell.iter().enumerate() {
            if take(i) {
                self.start[c as usize + 1] += 1;
            }
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.sorted.clear();
        self.sorted.resize(self.start[cells] as usize, 0);
        let mut fill = self.start[..cells].to_vec();
        for (i, &c) in cell.iter().enumerate() {
            if take(i) {
                self.sorted[fill[c as usize] as usize] = i as u32;
                fill[c as usize] += 1;
            }
        }
    }
    /// Every box in the 27 cells around cell `c` of `g`, with its place in `sorted`.
    #[inline]
    fn around(&self, g: &Grid, c: usize, mut f: impl FnMut(usize, usize)) {
        let d = g.d;
        let q = [c / (d[1] * d[2]), (c / d[2]) % d[1], c % d[2]];
        let r = |a: usize| q[a].saturating_sub(1)..=(q[a] + 1).min(d[a] - 1);
        for x in r(0) {
            for y in r(1) {
                let row = (x * d[1] + y) * d[2];
                let (z0, z1) = (q[2].saturating_sub(1), (q[2] + 1).min(d[2] - 1));
                // The z-neighbours of one (x, y) are contiguous in the sorted order.
                let (s, e) = (self.start[row + z0] as usize, self.start[row + z1 + 1] as usize);
                (s..e).for_each(|k| f(k, self.sorted[k] as usize));
            }
        }
    }
}

pub(super) const CHUNK: usize = 512;

/// A dense grid of `d` cells of size `cell` from `lo`, at most `budget` cells (the cell grows
/// by 1.5× until it fits).
#[derive(Clone, Copy, Debug)]
struct Grid {
    lo: [f32; 3],
    inv: f32,
    d: [usize; 3],
}

impl Grid {
    fn new(lo: [f32; 3], hi: [f32; 3], mut cell: f32, budget: usize) -> Self {
        let dims = |cell: f32| -> [usize; 3] { [0, 1, 2].map(|a| ((hi[a] - lo[a]) / cell) as usize + 1) };
        let mut d = dims(cell);
        while d.iter().map(|&x| x as f64).product::<f64>() > budget as f64 {
            cell *= 1.5;
            d = dims(cell);
        }
        Self { lo, inv: 1.0 / cell, d }
    }
    fn cells(&self) -> usize {
        self.d[0] * self.d[1] * self.d[2]
    }
    #[inline]
    fn coord(&self, p: [f32; 3]) -> [usize; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.lo[a]) * self.inv).max(0.0) as usize).min(self.d[a] - 1))
    }
    #[inline]
    fn index(&self, q: [usize; 3]) -> usize {
        (q[0] * self.d[1] + q[1]) * self.d[2] + q[2]
    }
}

/// The order key of each box (the cell of its centre on a grid of cells as large as the largest
/// box, over the centres' bounds) into `keys`; the grid and those bounds.
fn order_keys(boxes: &[Aabb], keys: &mut Vec<u32>) -> (Grid, [f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    let mut size = 0.0f32;
    for b in boxes {
        let c = b.centre();
        for a in 0..3 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
        size = size.max(b.extent());
    }
    let coarse = Grid::new(lo, hi, size.max(1e-12), 8 * boxes.len() + 64);
    keys.clear();
    keys.extend(boxes.iter().map(|b| coarse.index(coarse.coord(b.centre())) as u32));
    (coarse, lo, hi)
}

impl BroadPhase {
    /// The order keys of [`Self::pairs`] for `boxes` (see there), into `keys`.
    pub(super) fn keys(boxes: &[Aabb], keys: &mut Vec<u32>) {
        order_keys(boxes, keys);
    }

    /// Pairs `(i, j)`, `i < j`, of boxes that overlap and that `keep(i, j)` accepts, in increasing
    /// `i`, and for each `i` in increasing `(c(j), j)` with `c` the cell of `j`'s centre in a grid
    /// of cells as large as the largest box (an order that does not depend on how they are found).
    ///
    /// They are found on a finer grid, of cells twice the mean box size, binning each box no
    /// larger by its centre (with a copy of the boxes in cell order, so that a cell's neighbours
    /// are read in sequence); the few larger boxes (fast particles) are binned on the coarse grid
    /// instead, so that they do not coarsen the grid for all.
    pub fn pairs(&mut self, boxes: &[Aabb], keep: impl Fn(usize, usize) -> bool + Sync) -> Vec<(u32, u32)> {
        let n = boxes.len();
        if n < 2 {
            return Vec::new();
        }
        let (coarse, lo, hi) = order_keys(boxes, &mut self.coarse);
        let budget = 8 * n + 64;
        let mean: f64 = boxes.iter().map(|b| b.extent() as f64).sum();
        let cut = (2.0 * mean / n as f64) as f32;
        let fine = Grid::new(lo, hi, cut.max(1e-12), budget);
        self.fine.clear();
        self.fine
            .extend(boxes.iter().map(|b| fine.index(fine.coord(b.centre())) as u32));
        self.is_large.clear();
        self.is_large.extend(boxes.iter().map(|b| b.extent() > cut));
        let is_large = &self.is_large;
        self.small.build(&self.fine, fine.cells(), |i| !is_large[i]);
        self.small_boxes.clear();
        self.small_boxes
            .extend(self.small.sorted.iter().map(|&i| boxes[i as usize]));
        let any_large = is_large.iter().any(|&l| l);
        if any_large {
            self.large.build(&self.coarse, coarse.cells(), |i| is_large[i]);
            self.all.build(&self.coarse, coarse.cells(), |_| true);
        }
        let (key, cell) = (&self.coarse, &self.fine);
        let (small, small_boxes, all, large) = (&self.small, &self.small_boxes, &self.all, &self.large);
        pairs_in_chunks(n, |i, mine| {
            let bi = &boxes[i];
            let test = |j: usize, bj: &Aabb, mine: &mut Vec<(u32, u32)>| {
                if j > i && bi.overlaps(bj) && keep(i, j) {
                    mine.push((key[j], j as u32));
                }
            };
            if is_large[i] {
                all.around(&coarse, key[i] as usize, |_, j| test(j, &boxes[j], mine));
            } else {
                if any_large {
                    large.around(&coarse, key[i] as usize, |_, j| test(j, &boxes[j], mine));
                }
                small.around(&fine, cell[i] as usize, |at, j| test(j, &small_boxes[at], mine));
            }
        })
    }
}

/// The pairs `(i, j)` of `n` boxes, `i` ascending and each `i`'s partners in the order of the
/// keys `find(i, mine)` pushes with them as `(key, j)`; the boxes run in parallel chunks of
/// [`CHUNK`], concatenated in order, so the result does not depend on the thread count.
pub(super) fn pairs_in_chunks(n: usize, find: impl Fn(usize, &mut Vec<(u32, u32)>) + Sync) -> Vec<(u32, u32)> {
    let chunks: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| {
            let (mut out, mut mine) = (Vec::new(), Vec::new());
            for i in k * CHUNK..((k + 1) * CHUNK).min(n) {
                mine.clear();
                find(i, &mut mine);
                mine.sort_unstable();
                out.extend(mine.iter().map(|&(_, j)| (i as u32, j)));
            }
            out
        })
        .collect();
    chunks.concat()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxes(n: usize) -> Vec<Aabb> {
        // A pseudo-random cloud of small boxes.
        let mut s = 12345u64;
        let mut r = move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let c = [r(), r(), r()];
                let h = [0.01 + 0.02 * r(), 0.01 + 0.02 * r(), 0.01 + 0.02 * r()];
                Aabb {
                    lo: [c[0] - h[0], c[1] - h[1], c[2] - h[2]],
                    hi: [c[0] + h[0], c[1] + h[1], c[2] + h[2]],
                }
            })
            .collect()
    }

    #[test]
    fn grid_finds_exactly_the_overlapping_pairs_of_a_brute_force_search() {
        let b = boxes(2000);
        let mut bp = BroadPhase::default();
        let mut got = bp.pairs(&b, |_, _| true);
        got.sort_unstable();
        let mut want = Vec::new();
        for i in 0..b.len() {
            for j in i + 1..b.len() {
                if b[i].overlaps(&b[j]) {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert!(!want.is_empty());
        assert_eq!(got, want);
    }

    #[test]
    fn a_few_boxes_far_larger_than_the_rest_still_give_exactly_the_overlapping_pairs() {
        let mut b = boxes(2000);
        for (k, i) in [3usize, 500, 1999].into_iter().enumerate() {
            let h = 0.1 + 0.1 * k as f32;
            b[i].lo = b[i].lo.map(|x| x - h);
            b[i].hi = b[i].hi.map(|x| x + h);
        }
        let mut bp = BroadPhase::default();
        let got = bp.pairs(&b, |_, _| true);
        let mut want = Vec::new();
        for i in 0..b.len() {
            for j in i + 1..b.len() {
                if b[i].overlaps(&b[j]) {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert!(want.iter().filter(|p| p.0 == 500 || p.1 == 500).count() > 20);
        let mut sorted = got.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, want);
        // In increasing first index, and no pair twice.
        assert!(got.windows(2).all(|w| w[0].0 <= w[1].0 && w[0] != w[1]));
    }
}
