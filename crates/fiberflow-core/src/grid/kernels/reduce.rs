//! Deterministic parallel reductions: a sum is split into fixed chunks (the chunk size is the
//! caller's, part of what the result is), each chunk is reduced in a fixed order, and the partial
//! results are added in chunk order. The value therefore depends on the chunk size but never on
//! the rayon thread count or scheduling.

use rayon::prelude::*;
use std::ops::Range;

/// Where the entries past the last whole group of four go in a [`lane_sums`]: added one by one
/// after the four lanes are combined, or summed first and added to the combined lanes. Each caller
/// keeps its own order, so its results never change bits.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Tail {
    /// `((l0 + l1) + (l2 + l3)) + t0 + t1 + …`.
    Last,
    /// `(t0 + t1 + …) + ((l0 + l1) + (l2 + l3))`.
    First,
}

/// `Σ terms(a_i, b_i)` of `N` quantities in f64, each over four independent accumulators (lane
/// `l` takes the entries `i ≡ l mod 4` of the whole groups of four), the lanes combined pairwise
/// and the tail placed as `tail` says: a fixed order (deterministic) that vectorizes.
#[inline(always)]
pub(crate) fn lane_sums<const N: usize>(
    a: &[f32],
    b: &[f32],
    terms: impl Fn(f32, f32) -> [f64; N],
    tail: Tail,
) -> [f64; N] {
    let mut acc = [[0.0f64; 4]; N];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            let t = terms(x[l], y[l]);
            for q in 0..N {
                acc[q][l] += t[q];
            }
        }
    }
    let lanes = acc.map(|a| (a[0] + a[1]) + (a[2] + a[3]));
    let mut s = match tail {
        Tail::Last => lanes,
        Tail::First => [0.0; N],
    };
    for (x, y) in ra.iter().zip(rb) {
        let t = terms(*x, *y);
        for q in 0..N {
            s[q] += t[q];
        }
    }
    if tail == Tail::First {
        for q in 0..N {
            s[q] += lanes[q];
        }
    }
    s
}

/// `Σ a_i b_i` in f64 with four independent accumulators (a fixed order: deterministic).
#[inline]
pub(crate) fn dot_lanes(a: &[f32], b: &[f32]) -> f64 {
    lane_sums(a, b, |x, y| [x as f64 * y as f64], Tail::Last)[0]
}

/// `f` over the chunks `[c·chunk, (c+1)·chunk) ∩ [0, n)` of an index range, the results in chunk
/// order.
pub(crate) fn map_chunks<T: Send>(n: usize, chunk: usize, f: impl Fn(Range<usize>) -> T + Sync) -> Vec<T> {
    (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| f(c * chunk..((c + 1) * chunk).min(n)))
        .collect()
}

/// `f(start, part)` over the `chunk`-long parts of `a` (`start`: the part's first index), the
/// results in chunk order.
pub(crate) fn map_chunks_mut<A: Send, T: Send>(
    a: &mut [A],
    chunk: usize,
    f: impl Fn(usize, &mut [A]) -> T + Sync,
) -> Vec<T> {
    a.par_chunks_mut(chunk)
        .enumerate()
        .map(|(c, a)| f(c * chunk, a))
        .collect()
}

/// [`map_chunks_mut`] with a per-task scratch value made by `init`.
pub(crate) fn map_chunks_mut_init<A: Send, S, T: Send>(
    a: &mut [A],
    chunk: usize,
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, usize, &mut [A]) -> T + Sync + Send,
) -> Vec<T> {
    a.par_chunks_mut(chunk)
        .enumerate()
        .map_init(init, |s, (c, a)| f(s, c * chunk, a))
        .collect()
}

/// `f(start, part_a, part_b)` over the matching `chunk`-long parts of `a` and `b` (equal
/// lengths), the results in chunk order.
pub(crate) fn map_chunks_mut2<A: Send, B: Send, T: Send>(
    a: &mut [A],
    b: &mut [B],
    chunk: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) -> T + Sync,
) -> Vec<T> {
    debug_assert_eq!(a.len(), b.len());
    a.par_chunks_mut(chunk)
        .zip(b.par_chunks_mut(chunk))
        .enumerate()
        .map(|(c, (a, b))| f(c * chunk, a, b))
        .collect()
}

/// The partial sums added in order.
#[inline]
pub(crate) fn total(partial: &[f64]) -> f64 {
    partial.iter().sum()
}

/// The partial sums of `N` quantities added in order, each on its own.
#[inline]
pub(crate) fn totals<const N: usize>(partial: &[[f64; N]]) -> [f64; N] {
    partial.iter().fold([0.0; N], |mut acc, p| {
        for (a, v) in acc.iter_mut().zip(p) {
            *a += v;
        }
        acc
    })
}

/// Entries per chunk of [`det_sum`] and [`det_sum_range`].
const SUM_CHUNK: usize = 4096;

/// Deterministic parallel sum of `f(i, x_i)` over a slice (the same value for any thread count).
pub fn det_sum<T: Sync>(xs: &[T], f: impl Fn(usize, &T) -> f64 + Sync) -> f64 {
    total(&map_chunks(xs.len(), SUM_CHUNK, |r| {
        r.map(|i| f(i, &xs[i])).sum::<f64>()
    }))
}

/// Deterministic parallel sum of `f(i)` over an index range `0..n`.
pub fn det_sum_range(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    total(&map_chunks(n, SUM_CHUNK, |r| r.map(&f).sum::<f64>()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same sum, bitwise, with 1, 2 and 3 threads, and the exact value for integers.
    #[test]
    fn chunked_sums_do_not_depend_on_the_thread_count() {
        let n = if cfg!(miri) { 5_003 } else { 100_003 };
        let v: Vec<f32> = (0..n).map(|i| ((i * 7919) % 1009) as f32 * 1e-3 - 0.5).collect();
        let sums: Vec<(u64, u64)> = [1, 2, 3]
            .map(|t| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
                pool.install(|| {
                    let a = total(&map_chunks(v.len(), 1000, |r| dot_lanes(&v[r.clone()], &v[r])));
                    let b = det_sum(&v, |_, &x| x as f64);
                    (a.to_bits(), b.to_bits())
                })
            })
            .into();
        assert!(sums.iter().all(|s| *s == sums[0]));
        assert_eq!(det_sum_range(10_001, |i| i as f64), 50_005_000.0);
        let mut w = vec![1.0f32; 10_001];
        let p = map_chunks_mut(&mut w, 4096, |start, part| start as f64 + part.len() as f64);
        assert_eq!(p, vec![4096.0, 8192.0, 10_001.0]);
        assert_eq!(totals(&[[1.0, 2.0], [3.0, 4.0]]), [4.0, 6.0]);
    }

    /// The lanes and the tail in the documented orders, bitwise, on values whose sum depends on
    /// the order: `1e16` in the lanes absorbs each of two 1s added after it (f64 spacing 2 there)
    /// but not their sum added at once.
    #[test]
    fn lane_sums_add_lanes_and_tail_in_the_stated_order() {
        let v = [1e16f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0];
        let one = [1.0f32; 10];
        let big = 1e16f32 as f64;
        let last = lane_sums(&v, &one, |a, b| [a as f64 * b as f64], Tail::Last)[0];
        let first = lane_sums(&v, &one, |a, _| [a as f64], Tail::First)[0];
        assert_eq!(last, big);
        assert_eq!(first, big + 2.0);
        assert_eq!(last.to_bits(), dot_lanes(&v, &one).to_bits());
        let w = [3.0f32, 1.0, 2.0, 0.5, -1.0];
        let [sq, s] = lane_sums(&w, &w, |a, _| [a as f64 * a as f64, a as f64], Tail::First);
        assert_eq!([sq, s], [15.25, 5.5]);
    }
}
