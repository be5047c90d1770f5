//! Implicit viscosity: backward Euler `(I − ν·dt·∇²)uⁿ⁺¹ = u*`, one component at a time.
//!
//! The 7-point Laplacian acts on each face component. With `α = ν·dt/dx²`, row `f` reads
//! `(1 + α·D_f)·u_f − α·Σ_{unknown nbrs} u_n = u*_f + α·R_f`, where each of the six neighbours adds
//! to `D_f` and `R_f` according to what it is:
//! - an unknown face: weight 1 in `D`, an off-diagonal `−α`;
//! - a fixed face along the component's own axis (wall/inflow normal velocity known exactly at
//!   that point): weight 1, `R += u_known`;
//! - a no-slip wall half a cell away (domain no-slip/inflow/moving walls, obstacle surfaces seen by
//!   a tangential component): ghost `u_g = 2u_w − u_f`, weight 2, `R += 2u_w` (u_w is the wall's
//!   tangential velocity: the lid speed of a moving wall, 0 otherwise);
//! - a free-slip wall or an outflow face: ghost `u_g = u_f` (zero gradient), weight 0.
//!
//! The matrix is symmetric positive definite for any `α ≥ 0`, so the method is stable at any
//! `ν·dt/dx²`; it is solved by Jacobi-preconditioned CG warm-started from `u*`.

use crate::error::{SimError, SimResult};
use crate::fluid::advect::AdvectWorkspace;
use crate::grid::{det_sum_range, Boundary, DomainBoundaries, Face, FaceMasks, GridDims, MacVelocity};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of the implicit viscosity solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViscosityParams {
    /// Relative residual tolerance of the Jacobi-preconditioned CG. Default 1e-6.
    pub tolerance: f64,
    /// Iteration cap per component. Default 200.
    pub max_iterations: usize,
}

impl Default for ViscosityParams {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            max_iterations: 200,
        }
    }
}

/// Per-face stencil data: which neighbours are unknowns, the diagonal weight `D`, and whether a
/// known boundary value contributes to the right-hand side.
#[derive(Debug, Default)]
pub struct ViscosityWorkspace {
    dims: Option<GridDims>,
    /// Bits 0..6: neighbour (−x,+x,−y,+y,−z,+z) is an unknown; bit 6: face is an unknown;
    /// bit 7: a known boundary value enters the RHS.
    mask: [Vec<u8>; 3],
    /// Diagonal weight D (sum of neighbour weights).
    diag: [Vec<u8>; 3],
}

impl ViscosityWorkspace {
    pub fn bytes(&self) -> usize {
        self.mask.iter().chain(self.diag.iter()).map(Vec::len).sum()
    }
}

const UNKNOWN: u8 = 1 << 6;
const HAS_RHS: u8 = 1 << 7;

/// What a neighbour contributes.
enum Nbr {
    Unknown,
    Known(usize),
    Ghost { wall: f32 },
    ZeroGradient,
}

#[inline]
fn neighbour(dims: &GridDims, masks: &FaceMasks, bc: &DomainBoundaries, a: usize, idx: [usize; 3], dir: usize) -> Nbr {
    let b = dir / 2;
    let up = dir % 2 == 1;
    let s = dims.face_shape(a);
    let periodic = bc.periodic(b);
    let mut q = idx;
    if periodic {
        let len = dims.n[b];
        q[b] = if up { (q[b] + 1) % len } else { (q[b] + len - 1) % len };
    } else if up && q[b] + 1 < s[b] {
        q[b] += 1;
    } else if !up && q[b] > 0 {
        q[b] -= 1;
    } else {
        // Beyond the domain face (b, side).
        if b == a {
            return Nbr::ZeroGradient; // an open (outflow) face's outside
        }
        let face = Face::ALL[2 * b + usize::from(up)];
        return match bc.get(face) {
            Boundary::FreeSlip | Boundary::Outflow => Nbr::ZeroGradient,
            _ => Nbr::Ghost {
                wall: bc.wall_velocity(face, a, dims.face_pos(a, idx[0], idx[1], idx[2]), dims.extent()),
            },
        };
    }
    let n = dims.face(a, q[0], q[1], q[2]);
    if masks.fixed[a][n] != 0 {
        if b == a {
            Nbr::Known(n)
        } else {
            Nbr::Ghost { wall: 0.0 }
        }
    } else {
        Nbr::Unknown
    }
}

fn build(ws: &mut ViscosityWorkspace, dims: GridDims, masks: &FaceMasks, bc: &DomainBoundaries) {
    for a in 0..3 {
        let s = dims.face_shape(a);
        let mut mask = vec![0u8; dims.faces(a)];
        let mut diag = vec![0u8; dims.faces(a)];
        for k in 0..s[2] {
            for j in 0..s[1] {
                for i in 0..s[0] {
                    let f = dims.face(a, i, j, k);
                    let idx = [i, j, k];
                    let dup = bc.periodic(a) && idx[a] == dims.n[a];
                    if masks.fixed[a][f] != 0 || dup {
                        continue;
                    }
                    let (mut m, mut d) = (UNKNOWN, 0u8);
                    for dir in 0..6 {
                        match neighbour(&dims, masks, bc, a, idx, dir) {
                            Nbr::Unknown => {
                                m |= 1 << dir;
                                d += 1;
                            }
                            Nbr::Known(_) => {
                                m |= HAS_RHS;
                                d += 1;
                            }
                            Nbr::Ghost { .. } => {
                                m |= HAS_RHS;
                                d += 2;
                            }
                            Nbr::ZeroGradient => {}
                        }
                    }
                    mask[f] = m;
                    diag[f] = d;
                }
            }
        }
        ws.mask[a] = mask;
        ws.diag[a] = diag;
    }
    ws.dims = Some(dims);
}

/// Signed flat-index offset of the neighbour in direction `dir` of a face at `idx`, wrapping on
/// periodic axes (only used where the mask says that neighbour is an unknown).
#[inline]
fn nbr_offset(s: [usize; 3], len: [usize; 3], idx: [usize; 3], dir: usize) -> isize {
    let b = dir / 2;
    let stride = [1, s[0], s[0] * s[1]][b] as isize;
    if dir % 2 == 1 {
        if idx[b] + 1 < len[b] {
            stride
        } else {
            -((len[b] - 1) as isize) * stride
        }
    } else if idx[b] > 0 {
        -stride
    } else {
        (len[b] - 1) as isize * stride
    }
}

/// `out = A·x` on unknown faces, 0 elsewhere.
fn apply(
    dims: &GridDims,
    periodic: [bool; 3],
    a: usize,
    mask: &[u8],
    diag: &[u8],
    alpha: f32,
    x: &[f32],
    out: &mut [f32],
) {
    let s = dims.face_shape(a);
    let len = [0, 1, 2].map(|b| if periodic[b] { dims.n[b] } else { s[b] });
    out.par_chunks_mut(s[0]).enumerate().for_each(|(row, o)| {
        let j = row % s[1];
        let k = row / s[1];
        let base = row * s[0];
        // Row-constant offsets for ±y, ±z; x offsets only differ at the row ends.
        let oy = [nbr_offset(s, len, [0, j, k], 2), nbr_offset(s, len, [0, j, k], 3)];
        let oz = [nbr_offset(s, len, [0, j, k], 4), nbr_offset(s, len, [0, j, k], 5)];
        for (i, oi) in o.iter_mut().enumerate() {
            let f = base + i;
            let m = mask[f];
            if m & UNKNOWN == 0 {
                *oi = 0.0;
                continue;
            }
            let at = |off: isize| x[(f as isize + off) as usize];
            let mut sum = 0.0f32;
            if m & 1 != 0 {
                sum += at(nbr_offset(s, len, [i, j, k], 0));
            }
            if m & 2 != 0 {
                sum += at(nbr_offset(s, len, [i, j, k], 1));
            }
            if m & 4 != 0 {
                sum += at(oy[0]);
            }
            if m & 8 != 0 {
                sum += at(oy[1]);
            }
            if m & 16 != 0 {
                sum += at(oz[0]);
            }
            if m & 32 != 0 {
                sum += at(oz[1]);
            }
            *oi = (1.0 + alpha * diag[f] as f32) * x[f] - alpha * sum;
        }
    });
}

/// Diffuse `vel` implicitly over `dt` with kinematic viscosity `nu` (m²/s). Borrows the
/// advection scratch fields as CG vectors. Returns the CG iterations summed over components.
#[allow(clippy::too_many_arguments)]
pub fn diffuse(
    vel: &mut MacVelocity,
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    nu: f32,
    dt: f32,
    params: &ViscosityParams,
    scratch: &mut AdvectWorkspace,
    ws: &mut ViscosityWorkspace,
) -> SimResult<usize> {
    if nu == 0.0 {
        return Ok(0);
    }
    let dims = vel.dims;
    if ws.dims != Some(dims) {
        build(ws, dims, masks, bc);
    }
    let alpha = nu * dt / (dims.dx * dims.dx);
    let periodic = bc.periodic_axes();
    let mut total = 0;
    for a in 0..3 {
        let (mask, diag) = (&ws.mask[a], &ws.diag[a]);
        let s = dims.face_shape(a);
        let x = &mut vel.c[a];
        // b = u* + α R, kept in `q` first; then r = b − A x.
        let r = &mut scratch.tmp1.c[a];
        let d = &mut scratch.tmp2.c[a];
        let q = &mut scratch.src.c[a];
        {
            let xs: &[f32] = x;
            q.par_chunks_mut(s[0]).enumerate().for_each(|(row, o)| {
                let j = row % s[1];
                let k = row / s[1];
                let base = row * s[0];
                for (i, oi) in o.iter_mut().enumerate() {
                    let f = base + i;
                    let m = mask[f];
                    if m & UNKNOWN == 0 {
                        *oi = 0.0;
                        continue;
                    }
                    let mut rhs = xs[f];
                    if m & HAS_RHS != 0 {
                        for dir in 0..6 {
                            match neighbour(&dims, masks, bc, a, [i, j, k], dir) {
                                Nbr::Known(n) => rhs += alpha * xs[n],
                                Nbr::Ghost { wall } => rhs += 2.0 * alpha * wall,
                                _ => {}
                            }
                        }
                    }
                    *oi = rhs;
                }
            });
        }
        apply(&dims, periodic, a, mask, diag, alpha, x, r);
        r.par_iter_mut().zip(q.par_iter()).for_each(|(ri, bi)| *ri = bi - *ri);
        let bnorm = det_sum_range(q.len(), |i| (q[i] as f64).powi(2)).sqrt();
        if bnorm == 0.0 {
            continue;
        }
        let inv_diag = |f: usize| 1.0 / (1.0 + alpha * diag[f] as f32);
        // d = z = M⁻¹ r
        d.par_iter_mut()
            .enumerate()
            .for_each(|(f, di)| *di = r[f] * inv_diag(f));
        let mut rz = det_sum_range(r.len(), |f| r[f] as f64 * d[f] as f64);
        let mut it = 0;
        loop {
            let rnorm = det_sum_range(r.len(), |f| (r[f] as f64).powi(2)).sqrt();
            if rnorm <= params.tolerance * bnorm {
                break;
            }
            if it >= params.max_iterations {
                if !(rnorm.is_finite()) {
                    return Err(SimError::Diverged {
                        stage: "viscosity",
                        step: 0,
                        detail: "viscosity solve produced NaN/Inf".into(),
                    });
                }
                break;
            }
            apply(&dims, periodic, a, mask, diag, alpha, d, q);
            let dq = det_sum_range(d.len(), |f| d[f] as f64 * q[f] as f64);
            if dq <= 0.0 {
                break;
            }
            let step = (rz / dq) as f32;
            x.par_iter_mut().zip(d.par_iter()).for_each(|(xi, di)| *xi += step * di);
            r.par_iter_mut().zip(q.par_iter()).for_each(|(ri, qi)| *ri -= step * qi);
            let rz_new = det_sum_range(r.len(), |f| r[f] as f64 * r[f] as f64 * inv_diag(f) as f64);
            let beta = (rz_new / rz) as f32;
            rz = rz_new;
            d.par_iter_mut()
                .enumerate()
                .for_each(|(f, di)| *di = r[f] * inv_diag(f) + beta * *di);
            it += 1;
        }
        total += it;
        if periodic[a] {
            crate::fluid::boundary::sync_periodic_layer(x, &dims, a);
        }
    }
    Ok(total)
}
