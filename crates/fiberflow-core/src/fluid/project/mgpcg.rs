//! Multigrid-preconditioned conjugate gradient (McAdams, Sifakis & Teran 2010, "A parallel
//! multigrid Poisson solver for fluids simulation on large grids", SCA 2010).
//!
//! The preconditioner is one geometric V-cycle, matrix-free on every level:
//! - coarsening by 2 along every axis that allows it (an axis of 1 cell, or an odd periodic axis,
//!   is left as it is; an odd axis rounds up, its last coarse cell having one child layer);
//!   a coarse cell is fluid if any child is, a coarse face is open if any child face is, outflow
//!   (Dirichlet) and periodic sides carry over; the coarse operator is the finite-volume
//!   rediscretization of [`super::poisson`] with weights `c_a = vol/h_a²`;
//! - prolongation `P`: trilinear interpolation between cell centres (1-D weights ¾, ¼; §3.2 of
//!   the paper), with the missing neighbour beyond a wall taken equal to the cell itself (so `P`
//!   keeps constants, as Neumann walls require), 0 beyond an outflow face, wrapped when periodic;
//! - restriction `R = Pᵀ` exactly (built by transposing the 1-D tables), which with the volume
//!   weighting of the coarse operator makes the V-cycle a symmetric linear map;
//! - smoothing: red–black Gauss–Seidel, `ν` sweeps red→black before the coarse correction and
//!   `ν` sweeps black→red after (the adjoint order), starting from zero; the coarsest level gets a
//!   fixed number of forward then backward sweeps.
//! So the V-cycle is SPD (semi-definite with a null space handled by the caller) and CG may use
//! it as a preconditioner; the iteration count stays nearly constant as the grid is refined.

use super::poisson::{bit, Level, FLUID};
use rayon::prelude::*;

/// Gauss–Seidel sweeps before (and after) each coarse correction.
const NU: usize = 2;

/// 1-D prolongation weights from a coarse axis onto a fine axis and their transpose.
#[derive(Debug, Clone)]
struct Axis {
    /// Per fine index: two (coarse index, weight) pairs.
    p: Vec<[(u32, f32); 2]>,
    /// Per coarse index: up to four (fine index, weight) pairs (padded with weight 0).
    r: Vec<[(u32, f32); 4]>,
}

impl Axis {
    fn new(n: usize, factor: usize, periodic: bool, dirichlet: [bool; 2]) -> Self {
        if factor == 1 {
            return Self {
                p: (0..n).map(|f| [(f as u32, 1.0), (f as u32, 0.0)]).collect(),
                r: (0..n)
                    .map(|c| [(c as u32, 1.0), (c as u32, 0.0), (c as u32, 0.0), (c as u32, 0.0)])
                    .collect(),
            };
        }
        let nc = n.div_ceil(2);
        let p: Vec<[(u32, f32); 2]> = (0..n)
            .map(|f| {
                let i = f / 2;
                let j = if f % 2 == 0 { i as isize - 1 } else { i as isize + 1 };
                let iu = i as u32;
                if j >= 0 && (j as usize) < nc {
                    [(iu, 0.75), (j as u32, 0.25)]
                } else {
                    let side = usize::from(j >= 0);
                    if periodic {
                        let wrap = if side == 0 { nc - 1 } else { 0 };
                        [(iu, 0.75), (wrap as u32, 0.25)]
                    } else if dirichlet[side] {
                        [(iu, 0.75), (iu, 0.0)]
                    } else {
                        [(iu, 1.0), (iu, 0.0)]
                    }
                }
            })
            .collect();
        let mut lists: Vec<Vec<(u32, f32)>> = vec![Vec::new(); nc];
        for (f, pair) in p.iter().enumerate() {
            for &(c, w) in pair {
                if w != 0.0 {
                    lists[c as usize].push((f as u32, w));
                }
            }
        }
        let r = lists
            .iter()
            .map(|l| {
                assert!(l.len() <= 4 && !l.is_empty(), "multigrid restriction stencil");
                let mut a = [(l[0].0, 0.0f32); 4];
                a[..l.len()].copy_from_slice(l);
                a
            })
            .collect();
        Self { p, r }
    }
}

/// A coarse level, its transfer tables from the level above, and its vectors.
#[derive(Debug, Clone)]
struct Coarse {
    level: Level,
    axes: [Axis; 3],
    x: Vec<f32>,
    b: Vec<f32>,
    res: Vec<f32>,
}

/// The coarse levels below a fine level.
#[derive(Debug, Clone)]
pub(crate) struct Hierarchy {
    levels: Vec<Coarse>,
}

impl Hierarchy {
    pub fn new(fine: &Level) -> Self {
        let mut levels: Vec<Coarse> = Vec::new();
        loop {
            let parent = levels.last().map_or(fine, |c| &c.level);
            if parent.cells() <= 8 {
                break;
            }
            match coarsen(parent) {
                Some(c) => levels.push(c),
                None => break,
            }
        }
        Self { levels }
    }

    pub fn bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|c| c.level.bytes() + 4 * (c.x.capacity() + c.b.capacity() + c.res.capacity()))
            .sum()
    }

    /// Level shapes, fine to coarse (for diagnostics).
    pub fn shapes(&self) -> Vec<[usize; 3]> {
        self.levels.iter().map(|c| c.level.n).collect()
    }

    /// `z = V(r)`: one V-cycle from `z = 0` (`scratch` holds the fine residual).
    pub fn precondition(&mut self, fine: &Level, r: &[f32], z: &mut [f32], scratch: &mut [f32]) {
        vcycle(fine, r, z, scratch, &mut self.levels);
    }
}

fn coarsen(parent: &Level) -> Option<Coarse> {
    let n = parent.n;
    let factor: [usize; 3] = std::array::from_fn(|a| {
        if n[a] == 1 || (parent.periodic[a] && n[a] % 2 == 1) {
            1
        } else {
            2
        }
    });
    if factor == [1, 1, 1] {
        return None;
    }
    let nc: [usize; 3] = std::array::from_fn(|a| if factor[a] == 2 { n[a].div_ceil(2) } else { n[a] });
    // Children of coarse index `c` along axis `a`: `[lo, hi]` and the layer on each side.
    let kids = |a: usize, c: usize| -> (usize, usize) {
        if factor[a] == 2 {
            (2 * c, (2 * c + 1).min(n[a] - 1))
        } else {
            (c, c)
        }
    };
    let pm = &parent.mask;
    let cell = |i: usize, j: usize, k: usize| pm[i + n[0] * (j + n[1] * k)];
    let mut mask = vec![0u8; nc[0] * nc[1] * nc[2]];
    mask.par_chunks_mut(nc[0] * nc[1]).enumerate().for_each(|(kc, out)| {
        let (k0, k1) = kids(2, kc);
        for jc in 0..nc[1] {
            let (j0, j1) = kids(1, jc);
            for ic in 0..nc[0] {
                let (i0, i1) = kids(0, ic);
                let mut m = 0u8;
                for k in k0..=k1 {
                    for j in j0..=j1 {
                        for i in i0..=i1 {
                            let f = cell(i, j, k);
                            if f & FLUID == 0 {
                                continue;
                            }
                            m |= FLUID;
                            // A child contributes a face bit only from the layer on that side.
                            let on = [[i == i0, i == i1], [j == j0, j == j1], [k == k0, k == k1]];
                            for (a, sides) in on.iter().enumerate() {
                                for (s, &edge) in sides.iter().enumerate() {
                                    if edge {
                                        m |= f & bit(a, s);
                                    }
                                }
                            }
                        }
                    }
                }
                out[ic + nc[0] * jc] = m;
            }
        }
    });
    let h = std::array::from_fn(|a| parent.h[a] * factor[a] as f32);
    let level = Level::with_mask(nc, parent.periodic, parent.dirichlet, h, mask);
    let axes = std::array::from_fn(|a| Axis::new(n[a], factor[a], parent.periodic[a], parent.dirichlet[a]));
    let cells = level.cells();
    Some(Coarse {
        level,
        axes,
        x: vec![0.0; cells],
        b: vec![0.0; cells],
        res: vec![0.0; cells],
    })
}

fn vcycle(level: &Level, b: &[f32], x: &mut [f32], res: &mut [f32], rest: &mut [Coarse]) {
    match rest.split_first_mut() {
        None => {
            // Coarsest level: symmetric Gauss–Seidel, s forward then s backward sweeps from 0.
            let s = 2 * level.n.iter().copied().max().unwrap_or(1).max(2);
            level.sweep(x, b, 0, 1.0, true);
            level.sweep(x, b, 1, 1.0, false);
            for _ in 1..s {
                level.sweep_pair(x, b, true, 1.0);
            }
            for _ in 0..s {
                level.sweep_pair(x, b, false, 1.0);
            }
        }
        Some((next, tail)) => {
            level.sweep(x, b, 0, 1.0, true);
            level.sweep(x, b, 1, 1.0, false);
            for _ in 1..NU {
                level.sweep_pair(x, b, true, 1.0);
            }
            level.residual(x, b, res);
            restrict(&next.axes, level, res, &next.level, &mut next.b);
            vcycle(&next.level, &next.b, &mut next.x, &mut next.res, tail);
            prolong_add(&next.axes, level, &next.x, &next.level, x);
            for _ in 0..NU {
                level.sweep_pair(x, b, false, 1.0);
            }
        }
    }
}

/// `bc = R res` (`R = Pᵀ`, tensor product of the 1-D tables).
fn restrict(axes: &[Axis; 3], fine: &Level, res: &[f32], coarse: &Level, bc: &mut [f32]) {
    let [n0, n1, _] = fine.n;
    let [c0, c1, _] = coarse.n;
    bc.par_chunks_mut(c0 * c1).enumerate().for_each(|(kc, out)| {
        let rz = &axes[2].r[kc];
        for jc in 0..c1 {
            let ry = &axes[1].r[jc];
            for ic in 0..c0 {
                let o = ic + c0 * jc;
                if coarse.mask[kc * c0 * c1 + o] & FLUID == 0 {
                    out[o] = 0.0;
                    continue;
                }
                let rx = &axes[0].r[ic];
                let mut s = 0.0f32;
                for &(fk, wz) in rz {
                    if wz == 0.0 {
                        continue;
                    }
                    let mut sy = 0.0f32;
                    for &(fj, wy) in ry {
                        if wy == 0.0 {
                            continue;
                        }
                        let row = &res[n0 * (fj as usize + n1 * fk as usize)..];
                        let sx = rx[0].1 * row[rx[0].0 as usize]
                            + rx[1].1 * row[rx[1].0 as usize]
                            + rx[2].1 * row[rx[2].0 as usize]
                            + rx[3].1 * row[rx[3].0 as usize];
                        sy += wy * sx;
                    }
                    s += wz * sy;
                }
                out[o] = s;
            }
        }
    });
}

/// `x += P xc` on fluid cells.
fn prolong_add(axes: &[Axis; 3], fine: &Level, xc: &[f32], coarse: &Level, x: &mut [f32]) {
    let [n0, n1, _] = fine.n;
    let [c0, c1, _] = coarse.n;
    x.par_chunks_mut(n0 * n1).enumerate().for_each(|(k, out)| {
        let pz = &axes[2].p[k];
        for j in 0..n1 {
            let py = &axes[1].p[j];
            let base = n0 * (j + n1 * k);
            for i in 0..n0 {
                if fine.mask[base + i] & FLUID == 0 {
                    continue;
                }
                let px = &axes[0].p[i];
                let mut s = 0.0f32;
                for &(ck, wz) in pz {
                    for &(cj, wy) in py {
                        let row = &xc[c0 * (cj as usize + c1 * ck as usize)..];
                        let sx = px[0].1 * row[px[0].0 as usize] + px[1].1 * row[px[1].0 as usize];
                        s += wz * wy * sx;
                    }
                }
                out[i + n0 * j] += s;
            }
        }
    });
}
