//! The matrix-free backward-Euler operator of one velocity component: the face rows and their
//! neighbours (wrapping on periodic axes), the right-hand side `b = u* + α R`, and `A·x`.

use super::*;

/// Signed flat-index offset of the neighbour in direction `dir` of a face at `idx`, wrapping on
/// periodic axes (only used where the mask says that neighbour is an unknown).
#[inline]
pub(super) fn nbr_offset(s: [usize; 3], len: [usize; 3], idx: [usize; 3], dir: usize) -> isize {
    let b = dir / 2;
    wrap_offset(idx[b], len[b], dir % 2, [1, s[0], s[0] * s[1]][b])
}

/// The slabs (z-layers of `s0·s1` faces) below, at and above a row's: where its ±z neighbours
/// are read. Off a domain end the missing slab is replaced by another one (never read there:
/// the mask says those neighbours do not count).
pub(super) type Window<'a> = [&'a [f32]; 3];

/// The [`Window`] of slab `k` of a whole component `x`, wrapping on a periodic z-axis as
/// [`nbr_offset`] does.
#[inline]
pub(super) fn flat_window(x: &[f32], s: [usize; 3], len: [usize; 3], k: usize) -> Window<'_> {
    let slab = s[0] * s[1];
    let at = |kk: usize| &x[kk * slab..(kk + 1) * slab];
    let below = if k > 0 { k - 1 } else { len[2] - 1 };
    let above = if k + 1 < len[2] { k + 1 } else { k + 1 - len[2] };
    [at(below), at(k), at(above)]
}

/// One row (along x) of a component's faces: its position, its first face's index within its
/// slab, and the row-constant ±y neighbour offsets (wrapping off a wall side too, so that the
/// interior slices below always lie in range; the mask says which neighbours count).
pub(super) struct FaceRow {
    pub(super) j: usize,
    pub(super) k: usize,
    pub(super) base: usize,
    /// Index of the row's first face within its slab.
    pub(super) g: usize,
    pub(super) oy: [isize; 2],
}

impl FaceRow {
    #[inline]
    pub(super) fn new(s: [usize; 3], len: [usize; 3], row: usize) -> Self {
        let FaceRowAt { j, k, base } = face_row(s, row);
        Self {
            j,
            k,
            base,
            g: j * s[0],
            oy: [nbr_offset(s, len, [0, j, k], 2), nbr_offset(s, len, [0, j, k], 3)],
        }
    }

    /// The interior faces of the row in `win` and their −x, +x, −y, +y, −z, +z neighbours.
    #[inline]
    pub(super) fn interior<'a>(&self, win: Window<'a>, n0: usize) -> [&'a [f32]; 7] {
        let (g, mid) = (self.g, win[1]);
        let row = |off: isize| {
            let start = (g as isize + off) as usize;
            &mid[start + 1..start + n0 - 1]
        };
        [
            &mid[g + 1..g + n0 - 1],
            &mid[g..g + n0 - 2],
            &mid[g + 2..g + n0],
            row(self.oy[0]),
            row(self.oy[1]),
            &win[0][g + 1..g + n0 - 1],
            &win[2][g + 1..g + n0 - 1],
        ]
    }
}

/// Σ x over the unknown neighbours of the face at `idx` (index `g` within its slab, cell byte
/// `m`), `x` read through `win` — the general path for faces next to walls, obstacles or a
/// periodic wrap. `oy`: the row's ±y offsets.
#[inline]
pub(super) fn neighbour_sum(
    s: [usize; 3],
    len: [usize; 3],
    idx: [usize; 3],
    g: usize,
    m: u8,
    oy: [isize; 2],
    win: Window,
) -> f32 {
    let at = |off: isize| win[1][(g as isize + off) as usize];
    let mut sum = 0.0f32;
    if m & X_LO != 0 {
        sum += at(nbr_offset(s, len, idx, 0));
    }
    if m & X_HI != 0 {
        sum += at(nbr_offset(s, len, idx, 1));
    }
    if m & Y_LO != 0 {
        sum += at(oy[0]);
    }
    if m & Y_HI != 0 {
        sum += at(oy[1]);
    }
    if m & Z_LO != 0 {
        sum += win[0][g];
    }
    if m & Z_HI != 0 {
        sum += win[2][g];
    }
    sum
}

/// `Σ` of a face's six neighbours `[−x, +x, −y, +y, −z, +z]` (added in that order), each kept
/// only where the face's mask `m` says it is an unknown ([`keep_if_bit`]): the branch-free form
/// of [`neighbour_sum`] for the vectorized interior loops.
#[inline(always)]
pub(super) fn masked_neighbour_sum(m: u32, [xm, xp, ym, yp, zm, zp]: [f32; 6]) -> f32 {
    let keep = |v: f32, bit: u32| keep_if_bit(v, m, bit);
    keep(xm, face_shift(0, 0))
        + keep(xp, face_shift(0, 1))
        + keep(ym, face_shift(1, 0))
        + keep(yp, face_shift(1, 1))
        + keep(zm, face_shift(2, 0))
        + keep(zp, face_shift(2, 1))
}

/// The backward-Euler system of one velocity component: its face layout, stencil tables and
/// `α = ν·dt/dx²`.
pub(super) struct System<'a> {
    /// Which axis's faces (the component).
    pub(super) a: usize,
    /// Face shape, and the index range that wraps on each axis (`n` when periodic).
    pub(super) s: [usize; 3],
    pub(super) len: [usize; 3],
    /// The z-axis is periodic (its slabs wrap: no pipelined sweeps).
    pub(super) periodic_z: bool,
    pub(super) mask: &'a [u8],
    pub(super) diag: &'a [u8],
    pub(super) full_row: &'a [u8],
    /// The boundary parts of the right-hand side and where each row's start.
    pub(super) rhs: &'a [BoundaryRhs],
    pub(super) rhs_rows: &'a [u32],
    pub(super) alpha: f32,
    /// `1/(1 + α·D)` for every D (at most 2 per side, 12 in all).
    pub(super) inv_tab: [f32; 13],
}

impl<'a> System<'a> {
    pub(super) fn new(dims: GridDims, periodic: [bool; 3], a: usize, ws: &'a ViscosityWorkspace, alpha: f32) -> Self {
        let s = dims.face_shape(a);
        Self {
            a,
            s,
            len: [0, 1, 2].map(|b| if periodic[b] { dims.n[b] } else { s[b] }),
            periodic_z: periodic[2],
            mask: &ws.mask[a],
            diag: &ws.diag[a],
            full_row: &ws.full_row[a],
            rhs: &ws.rhs[a],
            rhs_rows: &ws.rhs_rows[a],
            alpha,
            inv_tab: std::array::from_fn(|dd| 1.0 / (1.0 + alpha * dd as f32)),
        }
    }

    #[inline]
    pub(super) fn inv_diag(&self, f: usize) -> f32 {
        self.inv_tab[self.diag[f] as usize]
    }

    /// Weak diffusion: the interior Jacobi contraction `6α/(1+6α)` is at most [`JACOBI_RHO`].
    pub(super) fn weak(&self) -> bool {
        6.0 * self.alpha / (1.0 + 6.0 * self.alpha) <= JACOBI_RHO
    }
}

/// Row `row` of `b = u* + α R`: `u*` on unknown faces (0 elsewhere), then the row's boundary
/// entries (see [`ViscosityWorkspace`]), their known faces read from `ustar`.
pub(super) fn rhs_row(sys: &System, ustar: &[f32], row: usize, out: &mut [f32]) {
    let (s, len, a) = (sys.s, sys.len, sys.a);
    let FaceRowAt { j, k, base } = face_row(s, row);
    let (xrow, mrow) = (&ustar[base..base + s[0]], &sys.mask[base..base + s[0]]);
    for ((q, &x), &m) in out.iter_mut().zip(xrow).zip(mrow) {
        *q = if m & UNKNOWN != 0 { x } else { 0.0 };
    }
    for e in &sys.rhs[sys.rhs_rows[row] as usize..sys.rhs_rows[row + 1] as usize] {
        let f = (e.face & FACE_BITS) as usize;
        let idx = [f - base, j, k];
        let mut add = e.ghost;
        for (bit, dir) in [(KNOWN_LO, 2 * a), (KNOWN_HI, 2 * a + 1)] {
            if e.face & bit != 0 {
                add += ustar[(f as isize + nbr_offset(s, len, idx, dir)) as usize];
            }
        }
        out[f - base] += sys.alpha * add;
    }
}

/// `out = A·x` on unknown faces, 0 elsewhere; returns `Σ x·out` (deterministic: per-row partial
/// sums added in row order). The same loops as [`sweep_row`]: the interior of each row branch-free
/// (plain on a full row, masked on any other), the end faces and x-wrapping rows face by face.
pub(super) fn apply(sys: &System, x: &[f32], out: &mut [f32]) -> f64 {
    let System {
        s,
        len,
        mask,
        diag,
        full_row,
        alpha,
        ..
    } = *sys;
    let partial = map_chunks_mut(out, s[0], |start, o| {
        let row = start / s[0];
        let fr = FaceRow::new(s, len, row);
        let (j, k, base, g, oy) = (fr.j, fr.k, fr.base, fr.g, fr.oy);
        let n0 = s[0];
        let win = flat_window(x, s, len, k);
        let face = |i: usize| -> f32 {
            let f = base + i;
            let m = mask[f];
            if m & UNKNOWN == 0 {
                return 0.0;
            }
            let sum = neighbour_sum(s, len, [i, j, k], g + i, m, oy, win);
            (1.0 + alpha * diag[f] as f32) * x[f] - alpha * sum
        };
        if n0 <= 2 || len[0] != n0 {
            for (i, v) in o.iter_mut().enumerate() {
                *v = face(i);
            }
        } else {
            let n = n0 - 2;
            let [c, l, r, ym, yp, zm, zp] = fr.interior(win, n0);
            let (c, l, r, ym, yp, zm, zp) = (&c[..n], &l[..n], &r[..n], &ym[..n], &yp[..n], &zm[..n], &zp[..n]);
            let oo = &mut o[1..n0 - 1];
            if full_row[row] != 0 {
                let dg = 1.0 + alpha * 6.0;
                for i in 0..n {
                    let sum = l[i] + r[i] + ym[i] + yp[i] + zm[i] + zp[i];
                    oo[i] = dg * c[i] - alpha * sum;
                }
            } else {
                let (ms, ds) = (&mask[base + 1..base + n0 - 1], &diag[base + 1..base + n0 - 1]);
                for i in 0..n {
                    let m = ms[i] as u32;
                    let sum = masked_neighbour_sum(m, [l[i], r[i], ym[i], yp[i], zm[i], zp[i]]);
                    let ax = (1.0 + alpha * ds[i] as f32) * c[i] - alpha * sum;
                    oo[i] = keep_if_bit(ax, m, UNKNOWN_SHIFT);
                }
            }
            o[0] = face(0);
            o[n0 - 1] = face(n0 - 1);
        }
        // `out` is 0 off the unknown faces.
        let mut dot = 0.0f64;
        for (v, xv) in o.iter().zip(&x[base..base + n0]) {
            dot += *xv as f64 * *v as f64;
        }
        dot
    });
    total(&partial)
}
