//! The staggered MAC (marker-and-cell) layout: the one written-down convention of fiberflow.
//!
//! A box of `nx × ny × nz` cubic cells of edge `dx` (metres), its lower corner at the origin.
//! Cell `(i, j, k)` spans `[i·dx, (i+1)·dx] × [j·dx, (j+1)·dx] × [k·dx, (k+1)·dx]`.
//!
//! | field | lives at (metres)                         | index range                         | flat index |
//! |-------|-------------------------------------------|-------------------------------------|------------|
//! | `p`   | cell centre `((i+½)dx, (j+½)dx, (k+½)dx)` | `i<nx, j<ny, k<nz`                  | `i + nx·(j + ny·k)` |
//! | `u`   | x-face `(i·dx, (j+½)dx, (k+½)dx)`         | `i≤nx, j<ny, k<nz`                  | `i + (nx+1)·(j + ny·k)` |
//! | `v`   | y-face `((i+½)dx, j·dx, (k+½)dx)`         | `i<nx, j≤ny, k<nz`                  | `i + nx·(j + (ny+1)·k)` |
//! | `w`   | z-face `((i+½)dx, (j+½)dx, k·dx)`         | `i<nx, j<ny, k≤nz`                  | `i + nx·(j + ny·k)` (with `nz+1` layers) |
//!
//! Face `i` of `u` separates cells `i−1` and `i`; faces `0` and `nx` lie on the domain walls.
//! On a periodic axis both boundary faces are stored and always hold the same value.
//! All quantities are SI: velocity m/s, pressure Pa, density kg/m³, kinematic viscosity m²/s,
//! force density (acceleration) m/s². Fields are `f32`; reductions are accumulated in `f64`.

use serde::{Deserialize, Serialize};

/// Grid dimensions and spacing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridDims {
    /// Cells along x, y, z.
    pub n: [usize; 3],
    /// Cell edge length (m).
    pub dx: f32,
}

impl GridDims {
    /// `nx × ny × nz` cells of size `dx` (m).
    pub fn new(nx: usize, ny: usize, nz: usize, dx: f32) -> Self {
        Self { n: [nx, ny, nz], dx }
    }
    #[inline]
    /// Cells along x.
    pub fn nx(&self) -> usize {
        self.n[0]
    }
    #[inline]
    /// Cells along y.
    pub fn ny(&self) -> usize {
        self.n[1]
    }
    #[inline]
    /// Cells along z.
    pub fn nz(&self) -> usize {
        self.n[2]
    }
    /// Number of cells.
    #[inline]
    pub fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    /// Domain extent (m).
    pub fn extent(&self) -> [f32; 3] {
        [
            self.n[0] as f32 * self.dx,
            self.n[1] as f32 * self.dx,
            self.n[2] as f32 * self.dx,
        ]
    }
    /// Shape of the face array of velocity component `axis` (0 = u, 1 = v, 2 = w).
    #[inline]
    pub fn face_shape(&self, axis: usize) -> [usize; 3] {
        let mut s = self.n;
        s[axis] += 1;
        s
    }
    /// Number of faces normal to `axis`.
    #[inline]
    pub fn faces(&self, axis: usize) -> usize {
        let s = self.face_shape(axis);
        s[0] * s[1] * s[2]
    }
    /// Flat index of cell `(i, j, k)`.
    #[inline]
    pub fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    /// Flat index of face `(i, j, k)` normal to `axis`.
    #[inline]
    pub fn face(&self, axis: usize, i: usize, j: usize, k: usize) -> usize {
        let s = self.face_shape(axis);
        i + s[0] * (j + s[1] * k)
    }
    /// World position (m) of face `(i, j, k)` normal to `axis`.
    #[inline]
    pub fn face_pos(&self, axis: usize, i: usize, j: usize, k: usize) -> [f32; 3] {
        let mut p = [
            (i as f32 + 0.5) * self.dx,
            (j as f32 + 0.5) * self.dx,
            (k as f32 + 0.5) * self.dx,
        ];
        p[axis] -= 0.5 * self.dx;
        p
    }
    /// World position (m) of the centre of cell `(i, j, k)`.
    #[inline]
    pub fn cell_pos(&self, i: usize, j: usize, k: usize) -> [f32; 3] {
        [
            (i as f32 + 0.5) * self.dx,
            (j as f32 + 0.5) * self.dx,
            (k as f32 + 0.5) * self.dx,
        ]
    }
}

/// The face-centred velocity field `(u, v, w)`, m/s, laid out as in the module table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MacVelocity {
    /// The grid.
    pub dims: GridDims,
    /// Components indexed by axis: `c[0] = u`, `c[1] = v`, `c[2] = w`.
    pub c: [Vec<f32>; 3],
}

impl MacVelocity {
    /// A zero field on `dims`.
    pub fn zeros(dims: GridDims) -> Self {
        Self {
            dims,
            c: [
                vec![0.0; dims.faces(0)],
                vec![0.0; dims.faces(1)],
                vec![0.0; dims.faces(2)],
            ],
        }
    }
    /// The x-face component.
    pub fn u(&self) -> &[f32] {
        &self.c[0]
    }
    /// The y-face component.
    pub fn v(&self) -> &[f32] {
        &self.c[1]
    }
    /// The z-face component.
    pub fn w(&self) -> &[f32] {
        &self.c[2]
    }
    /// Fill every face from a function of the face position.
    pub fn fill_with(&mut self, f: impl Fn(usize, [f32; 3]) -> f32 + Sync) {
        use rayon::prelude::*;
        let dims = self.dims;
        for axis in 0..3 {
            let s = dims.face_shape(axis);
            self.c[axis].par_chunks_mut(s[0]).enumerate().for_each(|(row, out)| {
                let j = row % s[1];
                let k = row / s[1];
                for (i, o) in out.iter_mut().enumerate() {
                    *o = f(axis, dims.face_pos(axis, i, j, k));
                }
            });
        }
    }

    /// Largest |u| over all faces (m/s); +∞ if any value is NaN or infinite.
    pub fn max_abs(&self) -> f32 {
        use rayon::prelude::*;
        self.c
            .iter()
            .map(|a| {
                a.par_chunks(4096)
                    .map(|c| match max_abs_finite(c) {
                        (_, true) => f32::INFINITY, // NaN or ±∞ somewhere
                        (m, false) => m,
                    })
                    .reduce(|| 0.0, f32::max)
            })
            .fold(0.0, f32::max)
    }
}

/// `(max |v| over the finite entries, whether any entry is NaN or ±∞)`, in eight lanes
/// (vectorizable).
#[inline]
pub(crate) fn max_abs_finite(v: &[f32]) -> (f32, bool) {
    let mut acc = [0.0f32; 8];
    let mut bad = [false; 8];
    let chunks = v.chunks_exact(8);
    let tail = chunks.remainder();
    for c in chunks {
        for l in 0..8 {
            let a = c[l].abs();
            let finite = a <= f32::MAX; // false for NaN and ±∞
            bad[l] |= !finite;
            acc[l] = if finite && a > acc[l] { a } else { acc[l] };
        }
    }
    let mut m = acc.iter().fold(0.0f32, |m, &a| m.max(a));
    let mut any_bad = bad.iter().any(|&b| b);
    for &x in tail {
        let a = x.abs();
        if a <= f32::MAX {
            m = m.max(a);
        } else {
            any_bad = true;
        }
    }
    (m, any_bad)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn face_positions_follow_the_documented_convention() {
        let d = GridDims::new(4, 5, 6, 0.5);
        assert_eq!(d.face_pos(0, 0, 0, 0), [0.0, 0.25, 0.25]);
        assert_eq!(d.face_pos(1, 1, 2, 0), [0.75, 1.0, 0.25]);
        assert_eq!(d.face_pos(2, 0, 0, 6), [0.25, 0.25, 3.0]);
        assert_eq!(d.faces(0), 5 * 5 * 6);
        assert_eq!(d.face(1, 3, 5, 5), d.faces(1) - 1);
    }
}
