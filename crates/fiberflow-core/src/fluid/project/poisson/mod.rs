//! The matrix-free pressure Poisson operator on one grid level; its red–black smoother
//! ([`red_black`]), the solvers' deterministic vector kernels ([`vectors`]) and the null space of
//! closed fluid regions ([`null_space`]).
//!
//! Finite-volume form: for a fluid cell `c`,
//! `(A x)_c = Σ_axes c_a · Σ_{open faces of c along a} (x_c − x_nbr)`,
//! where a face is *open* when its normal velocity is not prescribed. The neighbour across an
//! open face is a fluid cell (wrapping on periodic axes) or, on an outflow domain face, a ghost
//! with `x = 0` (Dirichlet). Fixed faces (walls, inflow, obstacles) drop out (Neumann).
//! On the fine grid `c_a = 1` and `A p = −(ρ dx/dt)·Σ_faces u*·n` is the projection's equation.
//! A coarse multigrid level with spacing `h_a` fine cells along axis `a` uses
//! `c_a = (h_0 h_1 h_2)/h_a²` (cell volume over face distance squared), so that the
//! volume-weighted restriction `R = Pᵀ` gives a consistent coarse problem.
//!
//! Each cell stores one byte: bit `2·axis + side` is set when that face is open, bit 6 when the
//! cell is fluid. The operator is SPD on each fluid component that touches an outflow face and
//! semi-definite (constants in its null space) on a component that does not.
//!
//! Reductions are summed per fixed chunk (z-slab or [`CHUNK`] entries) in f64 and the partial
//! sums added in order ([`crate::grid::kernels::reduce`]), so every result is bitwise the same for
//! any rayon thread count.

mod null_space;
mod red_black;
mod vectors;

use crate::grid::kernels::reduce::dot_lanes;
use crate::grid::kernels::{face_bit, wrap_nbr, wrap_offset, ALL_FACES};
use crate::grid::kernels::{X_HI, X_LO, Y_HI, Y_LO, Z_HI, Z_LO};
use crate::grid::{CellFlags, DomainBoundaries, FaceMasks};
pub(crate) use null_space::NullSpace;
use rayon::prelude::*;
use std::ops::Range;
pub(crate) use vectors::{dot, jacobi, r_update, x_update, x_update_xpby};

/// Bit 6 of a cell byte: the cell is fluid.
pub(crate) const FLUID: u8 = 1 << 6;
/// The six open-face bits.
const FACES: u8 = ALL_FACES;
/// Levels with fewer cells than this are smoothed, restricted and prolonged on one thread.
pub(crate) const SERIAL_CELLS: usize = 16 * 16 * 16;
/// Entries per chunk of the deterministic flat reductions.
pub(crate) const CHUNK: usize = 16384;

/// One grid level: its shape, boundary kinds and per-cell face byte.
#[derive(Debug, Clone)]
pub(crate) struct Level {
    pub n: [usize; 3],
    pub periodic: [bool; 3],
    /// Domain side `(axis, side)` is an outflow face (Dirichlet ghost 0).
    pub dirichlet: [[bool; 2]; 3],
    /// Cell size per axis in fine cells (1 on the fine level).
    pub h: [f32; 3],
    /// Operator weight per axis (`c_a` in the module docs).
    pub c: [f32; 3],
    /// `1/diag` for every combination of the six open-face bits (0 where the diagonal is 0).
    pub inv_diag: [f32; 64],
    pub mask: Vec<u8>,
    /// Per row `(j, k)`: 1 when every cell of the row but the two end cells is fluid with all six
    /// faces open (the common case: its interior takes a branch-free path).
    full_row: Vec<u8>,
    /// A row of zeros standing in for a missing neighbour row.
    zeros: Vec<f32>,
}

/// A fluid cell with all six faces open.
const FULL: u8 = FLUID | FACES;

impl Level {
    /// The fine level of a grid, from its solid flags, fixed-face masks and boundaries.
    pub fn fine(flags: &CellFlags, masks: &FaceMasks, bc: &DomainBoundaries) -> Self {
        let d = flags.dims;
        let n = d.n;
        let periodic = bc.periodic_axes();
        let mut dirichlet = [[false; 2]; 3];
        for (axis, dir) in dirichlet.iter_mut().enumerate() {
            for (side, v) in dir.iter_mut().enumerate() {
                *v = matches!(bc.faces[2 * axis + side], crate::grid::Boundary::Outflow);
            }
        }
        let slab = n[0] * n[1];
        let mut mask = vec![0u8; d.cells()];
        mask.par_chunks_mut(slab).enumerate().for_each(|(k, out)| {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    if flags.is_solid(i, j, k) {
                        continue;
                    }
                    let idx = [i, j, k];
                    let mut m = FLUID;
                    for axis in 0..3 {
                        for side in 0..2 {
                            let mut f = idx;
                            f[axis] += side;
                            if masks.fixed[axis][d.face(axis, f[0], f[1], f[2])] != 0 {
                                continue;
                            }
                            // Neighbour across the face: a cell (wrapped on a periodic axis) or,
                            // off the domain on an open face, the Dirichlet ghost.
                            if let Some(q) = wrap_nbr(idx[axis], n[axis], side, periodic[axis]) {
                                let mut nb = idx;
                                nb[axis] = q;
                                if flags.is_solid(nb[0], nb[1], nb[2]) {
                                    continue;
                                }
                            }
                            m |= face_bit(axis, side);
                        }
                    }
                    out[i + n[0] * j] = m;
                }
            }
        });
        Self::with_mask(n, periodic, dirichlet, [1.0; 3], mask)
    }

    /// A level of `n` cells of size `h` (fine cells) with the given cell bytes.
    pub fn with_mask(
        n: [usize; 3],
        periodic: [bool; 3],
        dirichlet: [[bool; 2]; 3],
        h: [f32; 3],
        mut mask: Vec<u8>,
    ) -> Self {
        // A periodic axis of one cell couples each cell to itself: no contribution to `A`, and
        // counting it in the diagonal would only damp the smoother.
        for a in 0..3 {
            if periodic[a] && n[a] == 1 {
                let clear = !(face_bit(a, 0) | face_bit(a, 1));
                mask.iter_mut().for_each(|m| *m &= clear);
            }
        }
        let vol = h[0] * h[1] * h[2];
        let c = [vol / (h[0] * h[0]), vol / (h[1] * h[1]), vol / (h[2] * h[2])];
        let mut inv_diag = [0.0f32; 64];
        for (m, v) in inv_diag.iter_mut().enumerate() {
            let m = m as u8;
            let mut diag = 0.0f32;
            for (axis, &ca) in c.iter().enumerate() {
                for side in 0..2 {
                    if m & face_bit(axis, side) != 0 {
                        diag += ca;
                    }
                }
            }
            *v = if diag > 0.0 { 1.0 / diag } else { 0.0 };
        }
        let full_row = mask
            .chunks(n[0])
            .map(|r| u8::from(r.len() > 2 && r[1..r.len() - 1].iter().all(|&m| m == FULL)))
            .collect();
        Self {
            n,
            periodic,
            dirichlet,
            h,
            c,
            inv_diag,
            mask,
            full_row,
            zeros: vec![0.0; n[0]],
        }
    }

    #[inline]
    pub fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    #[inline]
    pub fn slab(&self) -> usize {
        self.n[0] * self.n[1]
    }
    /// Minimum slabs per parallel task: coarse levels below [`SERIAL_CELLS`] run as one task on
    /// the calling thread (their work is smaller than the cost of handing it to another thread).
    #[inline]
    pub fn min_slabs(&self) -> usize {
        if self.cells() < SERIAL_CELLS {
            usize::MAX
        } else {
            1
        }
    }
    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.mask.capacity() + self.full_row.capacity() + 4 * self.zeros.capacity()
    }

    /// Start indices of the neighbour rows `(j−1, j+1, k−1, k+1)` of row `(j, k)`: `None` off a
    /// non-periodic domain side (the open-face bit then means a zero Dirichlet ghost).
    #[inline]
    fn nbr_rows(&self, j: usize, k: usize) -> [Option<usize>; 4] {
        let [n0, n1, n2] = self.n;
        let row = |j: usize, k: usize| n0 * (j + n1 * k);
        let [py, pz] = [self.periodic[1], self.periodic[2]];
        [
            wrap_nbr(j, n1, 0, py).map(|q| row(q, k)),
            wrap_nbr(j, n1, 1, py).map(|q| row(q, k)),
            wrap_nbr(k, n2, 0, pz).map(|q| row(j, q)),
            wrap_nbr(k, n2, 1, pz).map(|q| row(j, q)),
        ]
    }

    #[inline]
    fn row_slices<'a>(&'a self, x: &'a [f32], j: usize, k: usize) -> [&'a [f32]; 4] {
        let n0 = self.n[0];
        self.nbr_rows(j, k)
            .map(|o| o.map_or(&self.zeros[..], |b| &x[b..b + n0]))
    }

    /// Calls `f(i, m, (A x)_i)` for every cell of row `(j, k)`, given the row of `x` and its four
    /// neighbour rows `(j−1, j+1, k−1, k+1)` (zeros off a non-periodic side).
    #[inline(always)]
    fn for_row_ax_rows(
        &self,
        row: &[f32],
        nbrs: [&[f32]; 4],
        j: usize,
        k: usize,
        edges_only: bool,
        mut f: impl FnMut(usize, u8, f32),
    ) {
        let n0 = self.n[0];
        let base = n0 * (j + self.n[1] * k);
        let mrow = &self.mask[base..base + n0];
        let [ym, yp, zm, zp] = nbrs;
        let c = self.c;
        let px = self.periodic[0];
        let term = |m: u8, b: u8, xc: f32, v: f32| if m & b != 0 { xc - v } else { 0.0 };
        let cell = |i: usize, xl: f32, xr: f32| {
            let m = mrow[i];
            let xc = row[i];
            c[0] * (term(m, X_LO, xc, xl) + term(m, X_HI, xc, xr))
                + c[1] * (term(m, Y_LO, xc, ym[i]) + term(m, Y_HI, xc, yp[i]))
                + c[2] * (term(m, Z_LO, xc, zm[i]) + term(m, Z_HI, xc, zp[i]))
        };
        let edge_l = |i: usize| {
            if i > 0 {
                row[i - 1]
            } else if px {
                row[n0 - 1]
            } else {
                0.0
            }
        };
        let edge_r = |i: usize| {
            if i + 1 < n0 {
                row[i + 1]
            } else if px {
                row[0]
            } else {
                0.0
            }
        };
        if n0 <= 2 {
            for (i, &m) in mrow.iter().enumerate() {
                f(i, m, cell(i, edge_l(i), edge_r(i)));
            }
            return;
        }
        f(0, mrow[0], cell(0, edge_l(0), row[1]));
        if !edges_only {
            for i in 1..n0 - 1 {
                f(i, mrow[i], cell(i, row[i - 1], row[i + 1]));
            }
        }
        let l = n0 - 1;
        f(l, mrow[l], cell(l, row[l - 1], edge_r(l)));
    }

    /// Row `(j, k)` of `A x` (`b = None`) or of `b − A x` into `out` (the row's `n0` values).
    #[inline]
    pub(crate) fn row_into(&self, x: &[f32], j: usize, k: usize, b: Option<&[f32]>, out: &mut [f32]) {
        let n0 = self.n[0];
        let base = n0 * (j + self.n[1] * k);
        self.row_into_rows(&x[base..base + n0], self.row_slices(x, j, k), j, k, b, out);
    }

    /// [`Self::row_into`] given the row of `x` and its four neighbour rows (see
    /// [`Self::for_row_ax_rows`]).
    #[inline]
    pub(crate) fn row_into_rows(
        &self,
        row: &[f32],
        nbrs: [&[f32]; 4],
        j: usize,
        k: usize,
        b: Option<&[f32]>,
        out: &mut [f32],
    ) {
        let n0 = self.n[0];
        let full = n0 > 2 && self.full_row[j + self.n[1] * k] != 0;
        self.for_row_ax_rows(row, nbrs, j, k, full, |i, m, ax| {
            out[i] = match b {
                Some(b) if m != 0 => b[i] - ax,
                Some(_) => 0.0,
                None => ax,
            }
        });
        if !full {
            return;
        }
        // Interior of a row whose faces are all open: branch-free, vectorizable.
        let [ym, yp, zm, zp] = nbrs;
        let len = n0 - 2;
        let (l, c, r) = (&row[..len], &row[1..n0 - 1], &row[2..]);
        let (ym, yp, zm, zp) = (&ym[1..n0 - 1], &yp[1..n0 - 1], &zm[1..n0 - 1], &zp[1..n0 - 1]);
        let o = &mut out[1..n0 - 1];
        let [cx, cy, cz] = self.c;
        let dc = 2.0 * (cx + cy + cz);
        match b {
            Some(b) => {
                let b = &b[1..n0 - 1];
                for i in 0..len {
                    let ax = dc * c[i] - (cx * (l[i] + r[i]) + cy * (ym[i] + yp[i]) + cz * (zm[i] + zp[i]));
                    o[i] = b[i] - ax;
                }
            }
            None => {
                for i in 0..len {
                    o[i] = dc * c[i] - (cx * (l[i] + r[i]) + cy * (ym[i] + yp[i]) + cz * (zm[i] + zp[i]));
                }
            }
        }
    }

    /// `out = A x` and returns `x·out` (deterministic).
    pub fn apply_dot(&self, x: &[f32], out: &mut [f32]) -> f64 {
        self.sum_over_rows(out, |j, k, cells, o| {
            self.row_into(x, j, k, None, o);
            dot_lanes(o, &x[cells])
        })
    }

    /// `out = b − A x`; returns `‖out‖²` (deterministic).
    pub fn residual(&self, x: &[f32], b: &[f32], out: &mut [f32]) -> f64 {
        self.sum_over_rows(out, |j, k, cells, o| {
            self.row_into(x, j, k, Some(&b[cells]), o);
            dot_lanes(o, o)
        })
    }

    /// Fill `out` row by row, slabs in parallel: `row(j, k, cells, o)` writes row `(j, k)` (the
    /// flat indices `cells`) into `o` and returns its share of the sum. Returns the sum, per slab
    /// in row order and then in slab order (deterministic).
    #[inline]
    fn sum_over_rows(
        &self,
        out: &mut [f32],
        row: impl Fn(usize, usize, Range<usize>, &mut [f32]) -> f64 + Sync,
    ) -> f64 {
        let (n0, n1) = (self.n[0], self.n[1]);
        let partial: Vec<f64> = out
            .par_chunks_mut(self.slab())
            .with_min_len(self.min_slabs())
            .enumerate()
            .map(|(k, o)| {
                let mut s = 0.0f64;
                for j in 0..n1 {
                    let base = n0 * (j + n1 * k);
                    s += row(j, k, base..base + n0, &mut o[n0 * j..n0 * (j + 1)]);
                }
                s
            })
            .collect();
        partial.iter().sum()
    }

    /// Whether every neighbour of a cell is of the other colour (so a red–black sweep may run slab
    /// by slab in any pipeline order): true unless an axis is periodic with an odd cell count.
    pub fn pair_is_pointwise(&self) -> bool {
        (0..3).all(|a| !(self.periodic[a] && self.n[a] % 2 == 1))
    }

    /// The four neighbour rows `(j−1, j+1, k−1, k+1)` of row `(j, k)` when slab `k` is `mid` and
    /// slabs `k∓1` are `lo`/`hi` (`None` off a non-periodic side: zeros).
    pub fn rows_around<'a>(
        &'a self,
        j: usize,
        k: usize,
        lo: Option<&'a [f32]>,
        mid: &'a [f32],
        hi: Option<&'a [f32]>,
    ) -> [&'a [f32]; 4] {
        let n0 = self.n[0];
        let slab = self.slab();
        let zeros = &self.zeros[..];
        let [ym, yp, _, _] = self.nbr_rows(j, k).map(|o| o.map(|b| b - slab * k));
        let r = |s: Option<&'a [f32]>, off: usize| s.map_or(zeros, |s| &s[off..off + n0]);
        [
            r(ym.map(|_| mid), ym.unwrap_or(0)),
            r(yp.map(|_| mid), yp.unwrap_or(0)),
            r(lo, n0 * j),
            r(hi, n0 * j),
        ]
    }

    /// `(A x)_c` of cell `(i, j, k)` for an f64 vector (general neighbour logic; used for the
    /// true residual, not in the inner loops).
    #[inline]
    pub fn ax64(&self, x: &[f64], i: usize, j: usize, k: usize) -> f64 {
        let n = self.n;
        let strides = [1, n[0], n[0] * n[1]];
        let idx = [i, j, k];
        let c = i + n[0] * (j + n[1] * k);
        let m = self.mask[c];
        let xc = x[c];
        let mut s = 0.0f64;
        for axis in 0..3 {
            let mut sa = 0.0f64;
            for side in 0..2 {
                if m & face_bit(axis, side) == 0 {
                    continue;
                }
                let nb = if wrap_nbr(idx[axis], n[axis], side, self.periodic[axis]).is_some() {
                    x[(c as isize + wrap_offset(idx[axis], n[axis], side, strides[axis])) as usize]
                } else {
                    0.0
                };
                sa += xc - nb;
            }
            s += self.c[axis] as f64 * sa;
        }
        s
    }

    /// Row `(j, k)` of `A x` for the f64 iterate into `out` (the row's `n0` values): the general
    /// per-cell logic at the row ends and on rows with closed faces, a branch-free loop inside
    /// rows whose interior cells have all six faces open and four neighbour rows.
    pub fn row_ax64(&self, x: &[f64], j: usize, k: usize, out: &mut [f64]) {
        let n0 = self.n[0];
        let nbrs = self.nbr_rows(j, k);
        let full = n0 > 2 && self.full_row[j + self.n[1] * k] != 0 && nbrs.iter().all(Option::is_some);
        if !full {
            for (i, o) in out.iter_mut().enumerate().take(n0) {
                *o = self.ax64(x, i, j, k);
            }
            return;
        }
        out[0] = self.ax64(x, 0, j, k);
        out[n0 - 1] = self.ax64(x, n0 - 1, j, k);
        let base = n0 * (j + self.n[1] * k);
        let row = &x[base..base + n0];
        let [ym, yp, zm, zp] = nbrs.map(|o| {
            let b = o.unwrap_or(0);
            &x[b + 1..b + n0 - 1]
        });
        let (l, c, r) = (&row[..n0 - 2], &row[1..n0 - 1], &row[2..]);
        let [cx, cy, cz] = self.c.map(f64::from);
        for (i, o) in out[1..n0 - 1].iter_mut().enumerate() {
            let xc = c[i];
            *o = cx * ((xc - l[i]) + (xc - r[i]))
                + cy * ((xc - ym[i]) + (xc - yp[i]))
                + cz * ((xc - zm[i]) + (xc - zp[i]));
        }
    }
}
