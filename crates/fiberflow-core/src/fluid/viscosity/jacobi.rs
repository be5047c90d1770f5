//! Jacobi sweeps for weak diffusion: one row kernel in correction form, a full pass, and the
//! first sweeps pipelined over the z-slabs ([`crate::grid::kernels::slabs`]), with the stopping
//! rule on the true residual.

use super::*;

/// One Jacobi sweep of row `row` on its unknown faces (`y = x` elsewhere), in correction form
/// `y = x + r/(1+αD)` with `r = b − A x` (the same iterate as `D⁻¹(b + α Σ_nbrs x)`, but the
/// rounding of the reciprocal scales only the shrinking correction, so the sweeps add no bias to
/// Σu, the momentum). `x` is read through `win`, `b` is the row's right-hand side ([`rhs_row`]),
/// `res` a row of scratch; returns `‖r‖²` over the row (fixed-order sums).
///
/// The interior faces take a branch-free loop: the six-neighbour formula on a full row, else the
/// formula with each neighbour, the diagonal and the unknown flag taken from the face's mask (the
/// same values as the per-face path). Only the two end faces, and rows that wrap along x, take
/// the per-face path. The interior residuals are stored in `res` and summed from there in the
/// same four-float groups the loop wrote them in.
pub(super) fn sweep_row(sys: &System, row: usize, win: Window, b: &[f32], out: &mut [f32], res: &mut [f32]) -> f64 {
    let System {
        s,
        len,
        mask,
        diag,
        full_row,
        alpha,
        ref inv_tab,
        ..
    } = *sys;
    let fr = FaceRow::new(s, len, row);
    let (j, k, base, g, oy) = (fr.j, fr.k, fr.base, fr.g, fr.oy);
    let n0 = s[0];
    let x = &win[1][g..g + n0];
    // The per-face path: returns the face's residual (0 off the unknowns).
    let face = |i: usize, out: &mut [f32]| -> f32 {
        let f = base + i;
        let m = mask[f];
        if m & UNKNOWN == 0 {
            out[i] = x[i];
            return 0.0;
        }
        let sum = neighbour_sum(s, len, [i, j, k], g + i, m, oy, win);
        let rv = b[i] - ((1.0 + alpha * diag[f] as f32) * x[i] - alpha * sum);
        out[i] = x[i] + rv * inv_tab[diag[f] as usize];
        rv
    };
    // (On a periodic x-axis the u row's last unknown face wraps to face 0: per-face path.)
    if n0 <= 2 || len[0] != n0 {
        let mut rr = 0.0f64;
        for i in 0..n0 {
            let rv = face(i, out) as f64;
            rr += rv * rv;
        }
        return rr;
    }
    let [c, l, r, ym, yp, zm, zp] = fr.interior(win, n0);
    let bb = &b[1..n0 - 1];
    let (oo, rs) = (&mut out[1..n0 - 1], &mut res[1..n0 - 1]);
    if full_row[row] != 0 {
        let (dg, inv) = (1.0 + alpha * 6.0, inv_tab[6]);
        for i in 0..n0 - 2 {
            let sum = l[i] + r[i] + ym[i] + yp[i] + zm[i] + zp[i];
            let rv = bb[i] - (dg * c[i] - alpha * sum);
            rs[i] = rv;
            oo[i] = c[i] + rv * inv;
        }
    } else {
        // Equal lengths up front, so the loop has no bounds checks and vectorizes; each neighbour
        // is kept by its mask bit ([`masked_neighbour_sum`]).
        let n = n0 - 2;
        let (ms, ds) = (&mask[base + 1..base + n0 - 1], &diag[base + 1..base + n0 - 1]);
        let (c, l, r, ym, yp, zm, zp, bb) = (
            &c[..n],
            &l[..n],
            &r[..n],
            &ym[..n],
            &yp[..n],
            &zm[..n],
            &zp[..n],
            &bb[..n],
        );
        let (oo, rs) = (&mut oo[..n], &mut rs[..n]);
        for i in 0..n {
            let m = ms[i] as u32;
            let sum = masked_neighbour_sum(m, [l[i], r[i], ym[i], yp[i], zm[i], zp[i]]);
            let d = ds[i] as f32;
            let rv = bb[i] - ((1.0 + alpha * d) * c[i] - alpha * sum);
            let corr = rv * (1.0 / (1.0 + alpha * d));
            // Off the unknowns (bit 6 clear): residual 0, the face copied.
            rs[i] = keep_if_bit(rv, m, UNKNOWN_SHIFT);
            oo[i] = if m & u32::from(UNKNOWN) != 0 { c[i] + corr } else { c[i] };
        }
    }
    let (r0, r1) = (face(0, out) as f64, face(n0 - 1, out) as f64);
    let inner = &res[1..n0 - 1];
    dot_lanes(inner, inner) + (r0 * r0 + r1 * r1)
}

/// One Jacobi sweep ([`sweep_row`]) from `x` into `y`, `b` built from `ustar`; returns
/// `(‖r‖², ‖b‖²)`, `r` the residual of the input `x`, `b` over the unknown faces (`with_b`; else
/// 0) (deterministic: per-row sums added in row order).
pub(super) fn jacobi_sweep(sys: &System, ustar: &[f32], x: &[f32], y: &mut [f32], with_b: bool) -> (f64, f64) {
    let (s, len) = (sys.s, sys.len);
    let partial = map_chunks_mut_init(
        y,
        s[0],
        || (vec![0.0f32; s[0]], vec![0.0f32; s[0]]),
        |(b, res), start, o| {
            let row = start / s[0];
            rhs_row(sys, ustar, row, b);
            let rr = sweep_row(sys, row, flat_window(x, s, len, row / s[1]), b, o, res);
            // `b` is 0 off the unknown faces.
            [rr, if with_b { dot_lanes(b, b) } else { 0.0 }]
        },
    );
    let [rr, bb] = totals(&partial);
    (rr, bb)
}

/// Jacobi sweeps per pipelined pass ([`jacobi_block`]), and the fewest a solve takes.
pub(super) const BLOCK: usize = 3;
/// Fewest z-slabs per thread for the pipelined pass (each task recomputes up to 2·(BLOCK − 1)
/// halo slabs per sweep below the last; a thinner grid sweeps in full passes, all rows in parallel).
pub(super) const MIN_SLABS_PER_TASK: usize = 4;

/// [`BLOCK`] Jacobi sweeps from `x = u*` (`ustar`) in one pipelined pass over the z-slabs, the
/// same values bitwise as [`jacobi_sweep`] passes one after the other: sweep `s` runs one slab
/// behind sweep `s − 1`, so each slab's sweeps happen while it and its neighbours are in the
/// cache, and `b` is formed once per slab (three separate sweeps read their inputs and `b` from
/// memory three times; the block once). The iterates alternate between `r` (odd sweeps, so the last one) and `d`; each task writes only
/// its own slabs there, and the slabs its later sweeps need beyond its range (one more per
/// remaining sweep) it computes into private buffers from the read-only `ustar`, so no task reads
/// what another writes. Returns `‖r‖²` of each sweep's input and `‖b‖²` (per-row sums added in
/// row order, as [`jacobi_sweep`] adds them). Needs a non-periodic z-axis.
pub(super) fn jacobi_block(sys: &System, ustar: &[f32], r: &mut [f32], d: &mut [f32]) -> ([f64; BLOCK], f64) {
    debug_assert!(!sys.periodic_z);
    let [n0, n1, n2] = sys.s;
    let slab = n0 * n1;
    let per = slabs_per_task(n2, false);
    // Halo slabs beyond a task's range: sweep s (1-based) reaches BLOCK − s slabs, the odd sweeps
    // (in r) at most BLOCK − 1, the even ones (in d) BLOCK − 2.
    let (reach_r, reach_d) = (BLOCK - 1, BLOCK - 2);
    let per_task: Vec<Vec<[f64; BLOCK + 1]>> = r
        .par_chunks_mut(per * slab)
        .zip(d.par_chunks_mut(per * slab))
        .enumerate()
        .map(|(t, (rs, ds))| {
            let k0 = (t * per) as isize;
            let k1 = k0 + (rs.len() / slab) as isize;
            let (mut halo_r, mut halo_d) = (vec![0.0f32; 2 * reach_r * slab], vec![0.0f32; 2 * reach_d * slab]);
            let mut rbuf = TaskSlabs::new(rs, k0, &mut halo_r, reach_r, slab);
            let mut dbuf = TaskSlabs::new(ds, k0, &mut halo_d, reach_d, slab);
            // `b` of the last BLOCK slabs sweep 1 reached (slab v at v mod BLOCK): formed once per
            // slab, read by each sweep there.
            let mut b_ring = vec![0.0f32; BLOCK * slab];
            let mut res = vec![0.0f32; n0];
            let mut sums = vec![[0.0f64; BLOCK + 1]; (k1 - k0) as usize * n1];
            pipeline_order(k0, k1, BLOCK, |stage, v| {
                if v < 0 || v >= n2 as isize {
                    return;
                }
                let s = stage + 1;
                let (lo, hi) = ((v - 1).max(0), (v + 1).min(n2 as isize - 1));
                // Sweep s reads sweep s − 1's output (u* for the first) and writes its own.
                let (src, dst) = if s % 2 == 1 {
                    (&dbuf, &mut rbuf)
                } else {
                    (&rbuf, &mut dbuf)
                };
                let at = |w: isize| &ustar[w as usize * slab..(w as usize + 1) * slab];
                let win = if s == 1 {
                    [at(lo), at(v), at(hi)]
                } else {
                    [src.get(lo), src.get(v), src.get(hi)]
                };
                let out = dst.get_mut(v);
                let k = v as usize;
                let b_slab = &mut b_ring[(k % BLOCK) * slab..(k % BLOCK + 1) * slab];
                for (j, (o, b)) in out.chunks_exact_mut(n0).zip(b_slab.chunks_exact_mut(n0)).enumerate() {
                    let row = j + n1 * k;
                    if s == 1 {
                        rhs_row(sys, ustar, row, b);
                    }
                    let rr = sweep_row(sys, row, win, b, o, &mut res);
                    if (k0..k1).contains(&v) {
                        let sum = &mut sums[(v - k0) as usize * n1 + j];
                        sum[s - 1] = rr;
                        if s == 1 {
                            sum[BLOCK] = dot_lanes(b, b);
                        }
                    }
                }
            });
            sums
        })
        .collect();
    let mut rr = [0.0f64; BLOCK];
    let mut bb = 0.0f64;
    for sum in per_task.iter().flatten() {
        for (acc, v) in rr.iter_mut().zip(sum) {
            *acc += v;
        }
        bb += sum[BLOCK];
    }
    (rr, bb)
}

/// When the Jacobi sweeps stop, from the residual of each sweep's input.
pub(super) struct JacobiStop {
    tolerance: f64,
    max_iterations: usize,
    /// `min(6α, 1)`: a sweep shrinks the residual at least this much.
    contraction: f64,
    bnorm: f64,
    prev: f64,
}

impl JacobiStop {
    /// After sweep `it` (1-based), whose input had residual `‖r‖² = rr` (and `‖b‖² = bb` for the
    /// first): whether to stop.
    fn after(&mut self, it: usize, rr: f64, bb: f64) -> SimResult<bool> {
        if it == 1 {
            // b = 0 means u* = 0 on the unknowns, which the sweeps leave as it is (the solution).
            self.bnorm = bb.sqrt();
            if self.bnorm == 0.0 {
                return Ok(true);
            }
        }
        if !rr.is_finite() {
            return Err(diverged());
        }
        // The sweep maps residuals by `r ↦ αN D⁻¹ r` (N: the symmetric 0/1 matrix of unknown
        // neighbours, ‖N‖₂ ≤ 6; D ≥ 1), so the new iterate's residual is at most 6α·‖r‖: stop
        // once that bound meets the tolerance. A sweep that no longer halves the residual has
        // reached the f32 round-off floor (a tolerance below ~1e-7 cannot be met in f32): stop
        // there, as CG does.
        let bound = self.contraction * rr.sqrt();
        let stop = bound <= self.tolerance * self.bnorm || it >= self.max_iterations || rr > 0.25 * self.prev;
        self.prev = rr;
        Ok(stop)
    }
}

/// Jacobi sweeps from `x = u*` for weak diffusion (one pass each, cheaper than CG's three per
/// iteration): at least [`BLOCK`] of them (fewer only under a smaller iteration cap; a flow that
/// needed fewer gets the more accurate result), then one by one until [`JacobiStop`] says so. The
/// first [`BLOCK`] run as one pipelined pass ([`jacobi_block`]) where the grid allows it (a
/// non-periodic z-axis and at least [`MIN_SLABS_PER_TASK`] slabs per thread, else one pass each:
/// bitwise the same values, so the result does not depend on the thread count). `b` is formed row
/// by row from `u*`, which `x` keeps until the end; the iterates alternate between `r` and `d`, and
/// the last is swapped into `x`. Returns the sweeps.
pub(super) fn jacobi_solve(
    sys: &System,
    params: &ViscosityParams,
    x: &mut Vec<f32>,
    r: &mut Vec<f32>,
    d: &mut Vec<f32>,
) -> SimResult<usize> {
    let mut stop = JacobiStop {
        tolerance: params.tolerance,
        max_iterations: params.max_iterations,
        contraction: (6.0 * sys.alpha as f64).min(1.0),
        bnorm: 0.0,
        prev: f64::INFINITY,
    };
    let min_sweeps = BLOCK.min(params.max_iterations.max(1));
    let pipelined =
        !sys.periodic_z && min_sweeps == BLOCK && sys.s[2] >= MIN_SLABS_PER_TASK * rayon::current_num_threads();
    // Sweep `it` (1-based) writes r when odd, d when even; every sweep's residual goes through
    // `stop` (NaN checks included), and once it has said stop the sweeps end at `min_sweeps`.
    let (mut it, mut stopped) = (0, false);
    if pipelined {
        let (rr, bb) = jacobi_block(sys, x, r, d);
        for (n, &rr) in rr.iter().enumerate() {
            stopped |= stop.after(n + 1, rr, bb)?;
        }
        it = BLOCK;
    }
    while !(stopped && it >= min_sweeps) {
        let (rr, bb) = match it {
            0 => jacobi_sweep(sys, x, x, r, true),
            _ if it % 2 == 1 => jacobi_sweep(sys, x, r, d, false),
            _ => jacobi_sweep(sys, x, d, r, false),
        };
        it += 1;
        stopped |= stop.after(it, rr, bb)?;
    }
    std::mem::swap(x, if it % 2 == 1 { r } else { d });
    Ok(it)
}
