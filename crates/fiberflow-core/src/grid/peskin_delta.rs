//! Peskin's 4-point immersed-boundary delta function (Peskin 2002, *Acta Numerica* 11, eq. 6.27),
//! as an interpolation stencil on the MAC faces and, with the same weights, its adjoint (spreading).
//!
//! In grid units `r`, `φ(r) = (3 − 2|r| + √(1 + 4|r| − 4r²))/8` for `|r| ≤ 1`,
//! `φ(r) = (5 − 2|r| − √(−7 + 12|r| − 4r²))/8` for `1 ≤ |r| ≤ 2`, and 0 beyond. It satisfies
//! `Σ φ(r − j) = 1` and `Σ (r − j)·φ(r − j) = 0` (exact for linear fields in the interior) and
//! `Σ φ² = 3/8` independently of the offset, which spreads a point force smoothly over 4³ faces.
//!
//! Grid coordinates follow [`super::interp`]: along the face normal `x/dx`, across it `x/dx − ½`.
//! On a periodic axis indices wrap (the duplicate face `n` is folded onto face 0); off a periodic
//! axis they are clamped to the stored range, which folds the weights of nodes beyond the wall
//! onto the boundary layer, so the weights still sum to 1 and spreading stays the exact transpose
//! of interpolation.

use super::mac::GridDims;

/// 64 `(flat face index, weight)` pairs of one component; weights are ≥ 0 and sum to 1.
pub type Stencil64 = [(u32, f32); 64];

/// The 1D Peskin 4-point weight at offset `r` (grid units).
#[inline]
pub fn phi4(r: f32) -> f32 {
    let a = r.abs();
    if a <= 1.0 {
        (3.0 - 2.0 * a + (1.0 + 4.0 * a - 4.0 * a * a).max(0.0).sqrt()) * 0.125
    } else if a <= 2.0 {
        (5.0 - 2.0 * a - (-7.0 + 12.0 * a - 4.0 * a * a).max(0.0).sqrt()) * 0.125
    } else {
        0.0
    }
}

/// Indices and weights of the 4 nodes along one axis for grid coordinate `g`.
#[inline]
fn axis_nodes(g: f32, n_faces: usize, n_cells: usize, periodic: bool) -> ([usize; 4], [f32; 4]) {
    // Keep g in a range where the i64 conversion is exact; `floor` is a library call on baseline
    // x86-64, so it is done by truncation with a correction below zero.
    let g = if g.is_finite() { g.clamp(-1e9, 1e9) } else { 0.0 };
    let mut b = g as i64;
    if (b as f32) > g {
        b -= 1;
    }
    let t = g - b as f32;
    // Nodes b−1, b, b+1, b+2 at offsets t+1, t, t−1, t−2. The even/odd identity
    // Σ_even φ = Σ_odd φ = ½ (Peskin 2002, eq. 6.20) gives w0 and w3 from w1 and w2, so Σw = 1
    // holds to round-off.
    let w1 = phi4(t);
    let w2 = phi4(t - 1.0);
    let w = [(0.5 - w2).max(0.0), w1, w2, (0.5 - w1).max(0.0)];
    let mut idx = [0usize; 4];
    for (q, id) in idx.iter_mut().enumerate() {
        let i = b - 1 + q as i64;
        *id = if periodic {
            i.rem_euclid(n_cells as i64) as usize
        } else {
            i.clamp(0, n_faces as i64 - 1) as usize
        };
    }
    (idx, w)
}

/// The per-axis nodes of the face coordinate (`x/dx`) and the cell-centre coordinate
/// (`x/dx − ½`) of every axis at `pos`: the 1-D factors of all three components' stencils.
#[derive(Clone, Copy, Debug)]
pub struct Peskin4Nodes {
    face: [([usize; 4], [f32; 4]); 3],
    centre: [([usize; 4], [f32; 4]); 3],
}

impl Peskin4Nodes {
    #[inline]
    /// The stencil of a point at `pos` (m), wrapping on the `periodic` axes.
    pub fn new(dims: &GridDims, pos: [f32; 3], periodic: [bool; 3]) -> Self {
        let inv = 1.0 / dims.dx;
        let face = std::array::from_fn(|b| axis_nodes(pos[b] * inv, dims.n[b] + 1, dims.n[b], periodic[b]));
        let centre = std::array::from_fn(|b| axis_nodes(pos[b] * inv - 0.5, dims.n[b], dims.n[b], periodic[b]));
        Self { face, centre }
    }

    /// `(Σ w·field, Σ w²)` over the 64 faces of component `axis`, by separable sums:
    /// `Σ_c wz_c Σ_b wy_b Σ_a wx_a f_abc` and `Σw² = Σwx²·Σwy²·Σwz²` (the same weights as
    /// [`Self::for_each`], with fewer multiplications).
    #[inline]
    pub fn interpolate(&self, dims: &GridDims, axis: usize, field: &[f32]) -> (f32, f32) {
        let s = dims.face_shape(axis);
        let pick = |b: usize| if b == axis { self.face[b] } else { self.centre[b] };
        let ((ix, wx), (iy, wy), (iz, wz)) = (pick(0), pick(1), pick(2));
        let (sx, sxy) = (s[0], s[0] * s[1]);
        let mut total = 0.0f32;
        for c in 0..4 {
            let mut plane = 0.0f32;
            for b in 0..4 {
                let row = &field[sx * iy[b] + sxy * iz[c]..];
                let line = wx[0] * row[ix[0]] + wx[1] * row[ix[1]] + wx[2] * row[ix[2]] + wx[3] * row[ix[3]];
                plane += wy[b] * line;
            }
            total += wz[c] * plane;
        }
        let sq = |w: [f32; 4]| w.iter().map(|v| v * v).sum::<f32>();
        (total, sq(wx) * sq(wy) * sq(wz))
    }

    /// Add `value·w` onto the 64 faces of component `axis` in `part` (the component's faces from
    /// flat index `offset` on, which must hold the stencil); returns the amounts that landed on
    /// faces with `fixed == 0` and on the others. Separable: `value·wy·wz` once per row.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn spread(
        &self,
        dims: &GridDims,
        axis: usize,
        part: &mut [f32],
        offset: usize,
        fixed: &[u8],
        value: f32,
    ) -> (f32, f32) {
        let s = dims.face_shape(axis);
        let pick = |b: usize| if b == axis { self.face[b] } else { self.centre[b] };
        let ((ix, wx), (iy, wy), (iz, wz)) = (pick(0), pick(1), pick(2));
        let (sx, sxy) = (s[0], s[0] * s[1]);
        let (mut free, mut walls) = (0.0f32, 0.0f32);
        for c in 0..4 {
            let vc = value * wz[c];
            for b in 0..4 {
                let vbc = vc * wy[b];
                let row = sx * iy[b] + sxy * iz[c];
                for a in 0..4 {
                    let i = ix[a] + row;
                    let add = wx[a] * vbc;
                    part[i - offset] += add;
                    if fixed[i] == 0 {
                        free += add;
                    } else {
                        walls += add;
                    }
                }
            }
        }
        (free, walls)
    }

    /// Call `f(flat face index, weight)` for the 64 faces of component `axis` (the same order
    /// and values as [`peskin4_for_each`]).
    #[inline(always)]
    pub fn for_each(&self, dims: &GridDims, axis: usize, mut f: impl FnMut(usize, f32)) {
        let s = dims.face_shape(axis);
        let pick = |b: usize| if b == axis { self.face[b] } else { self.centre[b] };
        let ([ix, iy, iz], [wx, wy, wz]) = {
            let (a, b, c) = (pick(0), pick(1), pick(2));
            ([a.0, b.0, c.0], [a.1, b.1, c.1])
        };
        let (sx, sxy) = (s[0], s[0] * s[1]);
        for c in 0..4 {
            for b in 0..4 {
                let wbc = wy[b] * wz[c];
                let row = sx * iy[b] + sxy * iz[c];
                for a in 0..4 {
                    f(ix[a] + row, wx[a] * wbc);
                }
            }
        }
    }
}

/// Call `f(flat face index, weight)` for the 64 faces of the Peskin 4-point stencil of face
/// component `axis` at world position `pos` (m), without materializing the stencil.
#[inline(always)]
pub fn peskin4_for_each(
    dims: &GridDims,
    axis: usize,
    pos: [f32; 3],
    periodic: [bool; 3],
    mut f: impl FnMut(usize, f32),
) {
    let s = dims.face_shape(axis);
    let inv = 1.0 / dims.dx;
    let mut ix = [[0usize; 4]; 3];
    let mut wx = [[0f32; 4]; 3];
    for b in 0..3 {
        let g = if b == axis { pos[b] * inv } else { pos[b] * inv - 0.5 };
        let (i, w) = axis_nodes(g, s[b], dims.n[b], periodic[b]);
        ix[b] = i;
        wx[b] = w;
    }
    let (sx, sxy) = (s[0], s[0] * s[1]);
    for c in 0..4 {
        for b in 0..4 {
            let wbc = wx[1][b] * wx[2][c];
            let row = sx * ix[1][b] + sxy * ix[2][c];
            for a in 0..4 {
                f(ix[0][a] + row, wx[0][a] * wbc);
            }
        }
    }
}

/// The Peskin 4-point stencil of face component `axis` at world position `pos` (m).
#[inline]
pub fn peskin4_stencil(dims: &GridDims, axis: usize, pos: [f32; 3], periodic: [bool; 3]) -> Stencil64 {
    let mut out = [(0u32, 0.0f32); 64];
    let mut q = 0;
    peskin4_for_each(dims, axis, pos, periodic, |i, w| {
        out[q] = (i as u32, w);
        q += 1;
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_nodes_give_the_same_stencil() {
        let d = GridDims::new(9, 7, 6, 0.1);
        for periodic in [[false; 3], [true, false, true]] {
            for &p in &[[0.43f32, 0.31, 0.27], [0.01, 0.69, 0.05], [-0.02, 0.35, 0.61]] {
                let nodes = Peskin4Nodes::new(&d, p, periodic);
                for axis in 0..3 {
                    let mut a = Vec::new();
                    let mut b = Vec::new();
                    nodes.for_each(&d, axis, |i, w| a.push((i, w.to_bits())));
                    peskin4_for_each(&d, axis, p, periodic, |i, w| b.push((i, w.to_bits())));
                    assert_eq!(a, b, "{p:?} {periodic:?} axis {axis}");
                    // The separable interpolation equals the weighted sum.
                    let field: Vec<f32> = (0..d.faces(axis)).map(|i| ((i * 37) % 101) as f32 * 0.01).collect();
                    let (u, w2) = nodes.interpolate(&d, axis, &field);
                    let (mut u_ref, mut w2_ref) = (0.0f32, 0.0f32);
                    nodes.for_each(&d, axis, |i, w| {
                        u_ref += w * field[i];
                        w2_ref += w * w;
                    });
                    assert!(
                        (u - u_ref).abs() < 1e-5 && (w2 - w2_ref).abs() < 1e-6,
                        "{u} {u_ref} {w2} {w2_ref}"
                    );
                    // Separable spreading puts value·w on the same faces.
                    let fixed: Vec<u8> = (0..d.faces(axis)).map(|i| u8::from(i % 7 == 0)).collect();
                    let mut sp = vec![0.0f32; d.faces(axis)];
                    let (free, walls) = nodes.spread(&d, axis, &mut sp, 0, &fixed, 2.5);
                    let mut sp_ref = vec![0.0f32; d.faces(axis)];
                    nodes.for_each(&d, axis, |i, w| sp_ref[i] += 2.5 * w);
                    for (a, b) in sp.iter().zip(&sp_ref) {
                        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
                    }
                    let on_fixed: f32 = sp_ref.iter().zip(&fixed).filter(|(_, &f)| f != 0).map(|(v, _)| v).sum();
                    assert!((walls - on_fixed).abs() < 1e-5 && (free + walls - 2.5).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn weights_sum_to_one_and_have_zero_first_moment() {
        for &t in &[0.0f32, 0.1, 0.25, 0.5, 0.73, 0.999] {
            let w = [phi4(t + 1.0), phi4(t), phi4(t - 1.0), phi4(t - 2.0)];
            let sum: f32 = w.iter().sum();
            let m1: f32 = w.iter().enumerate().map(|(q, w)| (t + 1.0 - q as f32) * w).sum();
            let m2: f32 = w.iter().map(|w| w * w).sum();
            assert!((sum - 1.0).abs() < 1e-6, "t={t}: Σφ = {sum}");
            assert!(m1.abs() < 1e-6, "t={t}: Σrφ = {m1}");
            assert!((m2 - 0.375).abs() < 1e-6, "t={t}: Σφ² = {m2}");
            let (_, aw) = axis_nodes(7.0 + t, 20, 19, false);
            for q in 0..4 {
                assert!((aw[q] - w[q]).abs() < 1e-6, "t={t} node {q}: {} vs {}", aw[q], w[q]);
            }
        }
    }
}
