//! The backward-Euler stencil of each velocity component, tabulated once per grid and boundary
//! set: per face, which of its six neighbours are unknowns, the diagonal weight `D` and the
//! boundary part `R` of the right-hand side (see the module docs of [`super`]).

use super::*;

/// Per-face stencil data: which neighbours are unknowns, the diagonal weight `D`, and whether a
/// known boundary value contributes to the right-hand side.
#[derive(Debug, Default)]
pub struct ViscosityWorkspace {
    pub(super) dims: Option<GridDims>,
    /// Bits 0..6: neighbour (−x,+x,−y,+y,−z,+z) is an unknown; bit 6: face is an unknown;
    /// bit 7: a known boundary value enters the RHS.
    pub(super) mask: [Vec<u8>; 3],
    /// Diagonal weight D (sum of neighbour weights).
    pub(super) diag: [Vec<u8>; 3],
    /// Per row along x: 1 when every face of the row but the two end faces is an unknown with six
    /// unknown neighbours (only those two then take the general path).
    pub(super) full_row: [Vec<u8>; 3],
    /// Faces whose right-hand side has a known boundary part `α·R_f`: `R_f` is
    /// `Σ u[known] + ghost`, the known faces' values read at solve time (inflow speeds may change).
    pub(super) rhs: [Vec<BoundaryRhs>; 3],
    /// Per row along x: where its entries of `rhs` start (`rows + 1` prefix offsets; `rhs` is in
    /// face order).
    pub(super) rhs_rows: [Vec<u32>; 3],
    /// The boundaries the tables were built for (rebuilt when they change).
    pub(super) bc: Option<DomainBoundaries>,
}

/// The boundary part of one face's right-hand side (8 bytes).
#[derive(Debug, Clone, Copy)]
pub(super) struct BoundaryRhs {
    /// Flat face index in bits 0..30; bit 30 (31): the face below (above) along the component's
    /// own axis is a fixed face whose value enters the right-hand side.
    pub(super) face: u32,
    /// `Σ 2·u_wall` over the no-slip walls half a cell away.
    pub(super) ghost: f32,
}

pub(super) const KNOWN_LO: u32 = 1 << 30;
pub(super) const KNOWN_HI: u32 = 1 << 31;
pub(super) const FACE_BITS: u32 = KNOWN_LO - 1;

impl ViscosityWorkspace {
    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.mask
            .iter()
            .chain(&self.diag)
            .chain(&self.full_row)
            .map(Vec::len)
            .sum::<usize>()
            + self
                .rhs
                .iter()
                .map(|r| r.capacity() * std::mem::size_of::<BoundaryRhs>())
                .sum::<usize>()
            + self.rhs_rows.iter().map(|r| 4 * r.capacity()).sum::<usize>()
    }
}

/// Bit 6 of a face byte: the face is an unknown (bits 0..6: which neighbours are,
/// [`crate::grid::kernels::face_bit`]).
pub(super) const UNKNOWN: u8 = 1 << 6;
/// [`UNKNOWN`]'s bit index.
pub(super) const UNKNOWN_SHIFT: u32 = UNKNOWN.trailing_zeros();
/// Largest interior Jacobi contraction for which Jacobi sweeps replace CG (≈ 3–4 sweeps per
/// decade of residual at the limit, about what CG costs there).
pub(super) const JACOBI_RHO: f32 = 0.15;
pub(super) const HAS_RHS: u8 = 1 << 7;
/// An unknown face whose six neighbours are all unknowns.
pub(super) const FULL: u8 = UNKNOWN | ALL_FACES;

/// What a neighbour contributes.
pub(super) enum Nbr {
    Unknown,
    Known(usize),
    Ghost { wall: f32 },
    ZeroGradient,
}

#[inline]
pub(super) fn neighbour(
    dims: &GridDims,
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    a: usize,
    idx: [usize; 3],
    dir: usize,
) -> Nbr {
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

pub(super) fn build(ws: &mut ViscosityWorkspace, dims: GridDims, masks: &FaceMasks, bc: &DomainBoundaries) {
    for a in 0..3 {
        let s = dims.face_shape(a);
        let mut mask = vec![0u8; dims.faces(a)];
        let mut diag = vec![0u8; dims.faces(a)];
        let mut rhs = Vec::new();
        let len = [0, 1, 2].map(|b| if bc.periodic(b) { dims.n[b] } else { s[b] });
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
                    assert!(
                        f < FACE_BITS as usize,
                        "viscosity: grid too large for the boundary table"
                    );
                    let mut entry = BoundaryRhs {
                        face: f as u32,
                        ghost: 0.0,
                    };
                    for dir in 0..6 {
                        match neighbour(&dims, masks, bc, a, idx, dir) {
                            Nbr::Unknown => {
                                m |= face_bit(dir / 2, dir % 2);
                                d += 1;
                            }
                            Nbr::Known(n) => {
                                m |= HAS_RHS;
                                d += 1;
                                // Known faces lie along the own axis (wrapping when periodic).
                                debug_assert_eq!(n as isize, f as isize + nbr_offset(s, len, idx, dir));
                                entry.face |= if dir % 2 == 0 { KNOWN_LO } else { KNOWN_HI };
                            }
                            Nbr::Ghost { wall } => {
                                m |= HAS_RHS;
                                d += 2;
                                entry.ghost += 2.0 * wall;
                            }
                            Nbr::ZeroGradient => {}
                        }
                    }
                    mask[f] = m;
                    diag[f] = d;
                    if m & HAS_RHS != 0 {
                        rhs.push(entry);
                    }
                }
            }
        }
        ws.full_row[a] = mask
            .chunks_exact(s[0])
            .map(|row| u8::from(s[0] > 2 && row[1..s[0] - 1].iter().all(|&m| m == FULL)))
            .collect();
        let rows = s[1] * s[2];
        let mut starts = vec![0u32; rows + 1];
        for e in &rhs {
            starts[(e.face & FACE_BITS) as usize / s[0] + 1] += 1;
        }
        for r in 0..rows {
            starts[r + 1] += starts[r];
        }
        ws.rhs_rows[a] = starts;
        ws.mask[a] = mask;
        ws.diag[a] = diag;
        ws.rhs[a] = rhs;
    }
    ws.dims = Some(dims);
    ws.bc = Some(bc.clone());
}
