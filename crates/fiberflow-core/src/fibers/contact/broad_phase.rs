//! Broad phase: candidate capsule pairs from a uniform grid, O(n) in the number of segments.
//!
//! Each capsule is bounded by an axis-aligned box (its swept motion over the step, inflated by its
//! contact radius and a slack). The cell size is the largest box extent, so two overlapping boxes
//! have their centres in the same or neighbouring cells: each capsule is binned once, by its box
//! centre (a stable counting sort over a dense grid covering the centres; the cell is enlarged
//! when that grid would exceed 8 cells per capsule), and looks at the 27 cells around its own for
//! partners of a higher index. Capsules are processed in fixed chunks in parallel and the chunks'
//! pairs concatenated in order, so the list is identical for any thread count.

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
    fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|a| self.lo[a] <= o.hi[a] && o.lo[a] <= self.hi[a])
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

/// Reusable scratch of the grid.
#[derive(Clone, Debug, Default)]
pub struct BroadPhase {
    cell_of: Vec<u32>,
    start: Vec<u32>,
    sorted: Vec<u32>,
}

const CHUNK: usize = 512;

impl BroadPhase {
    /// Pairs `(i, j)`, `i < j`, of boxes that overlap and that `keep(i, j)` accepts, in increasing
    /// `i` (for each `i`, in cell then index order).
    pub fn pairs(&mut self, boxes: &[Aabb], keep: impl Fn(usize, usize) -> bool + Sync) -> Vec<(u32, u32)> {
        let n = boxes.len();
        if n < 2 {
            return Vec::new();
        }
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let mut size = 0.0f32;
        for b in boxes {
            let c = b.centre();
            for a in 0..3 {
                lo[a] = lo[a].min(c[a]);
                hi[a] = hi[a].max(c[a]);
                size = size.max(b.hi[a] - b.lo[a]);
            }
        }
        let size = size.max(1e-12);
        let mut cell = size;
        let dims = |cell: f32| -> [usize; 3] { [0, 1, 2].map(|a| ((hi[a] - lo[a]) / cell) as usize + 1) };
        let budget = 8 * n + 64;
        let mut d = dims(cell);
        while d.iter().map(|&x| x as f64).product::<f64>() > budget as f64 {
            cell *= 1.5;
            d = dims(cell);
        }
        let cells = d[0] * d[1] * d[2];
        let inv = 1.0 / cell;
        let coord = |c: [f32; 3]| -> [usize; 3] { [0, 1, 2].map(|a| (((c[a] - lo[a]) * inv) as usize).min(d[a] - 1)) };
        self.cell_of.clear();
        self.cell_of.extend(boxes.iter().map(|b| {
            let q = coord(b.centre());
            ((q[0] * d[1] + q[1]) * d[2] + q[2]) as u32
        }));
        // Stable counting sort: cell contents in increasing index.
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        let mut fill = self.start[..cells].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        let (start, sorted, cell_of) = (&self.start, &self.sorted, &self.cell_of);
        let chunks: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|k| {
                let mut out = Vec::new();
                for i in k * CHUNK..((k + 1) * CHUNK).min(n) {
                    let c = cell_of[i] as usize;
                    let q = [c / (d[1] * d[2]), (c / d[2]) % d[1], c % d[2]];
                    let r = |a: usize| q[a].saturating_sub(1)..=(q[a] + 1).min(d[a] - 1);
                    for x in r(0) {
                        for y in r(1) {
                            let row = (x * d[1] + y) * d[2];
                            let (z0, z1) = (q[2].saturating_sub(1), (q[2] + 1).min(d[2] - 1));
                            // The z-neighbours of one (x, y) are contiguous in the sorted order.
                            let (s, e) = (start[row + z0] as usize, start[row + z1 + 1] as usize);
                            for &j in &sorted[s..e] {
                                let j = j as usize;
                                if j > i && boxes[i].overlaps(&boxes[j]) && keep(i, j) {
                                    out.push((i as u32, j as u32));
                                }
                            }
                        }
                    }
                }
                out
            })
            .collect();
        chunks.concat()
    }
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
}
