//! Trilinear interpolation of MAC face fields at arbitrary points, and its adjoint (spreading);
//! the clamped Catmull–Rom cubic of the advection is [`sample_cubic`].
//!
//! Sampling component `axis` at world position `x` (m): along `axis` the grid coordinate is
//! `x/dx` (faces sit on integer coordinates), along the two other axes `x/dx − ½` (faces sit at
//! cell-centre heights). Off a periodic axis the coordinate is clamped to the stored range, which
//! extrapolates with zero gradient outside it. On a periodic axis it wraps, and the duplicate face
//! `n` is folded onto face `0`, so every stencil names each degree of freedom once and spreading
//! with [`trilinear_stencil`] is exactly the transpose of interpolating with it.

#[cfg(target_arch = "x86_64")]
mod avx2;
mod catmull_rom;
#[cfg(target_arch = "x86_64")]
mod catmull_rom_avx2;
#[cfg(target_arch = "x86_64")]
mod periodic_avx2;

pub use catmull_rom::sample_cubic;

use super::mac::{GridDims, MacVelocity};
#[cfg(target_arch = "x86_64")]
use avx2::backtrace_row8_avx2;

/// How a semi-Lagrangian row samples the advected field at its departure points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interp {
    /// Trilinear ([`VelocitySampler::component`]).
    Trilinear,
    /// Clamped Catmull–Rom ([`sample_cubic`]).
    CatmullRom,
}

/// One x-row of faces of component `axis` at `(j, k)`, as a semi-Lagrangian row reads it: the
/// face-centre velocities `u1` (the backtrace's first RK stage), the advected component `qa` and
/// the fixed-face marks `fixed`, each from the row's first face.
#[derive(Clone, Copy)]
pub struct FaceRow<'a> {
    /// Component (0, 1, 2 for u, v, w).
    pub axis: usize,
    /// Row index along y.
    pub j: usize,
    /// Row index along z.
    pub k: usize,
    /// Velocity (m/s) at each face centre of the row.
    pub u1: &'a [[f32; 3]],
    /// The advected field's component `axis` from the row's first face.
    pub qa: &'a [f32],
    /// Non-zero where a face is fixed (it keeps `qa`).
    pub fixed: &'a [u8],
}

/// Eight `(flat face index, weight)` pairs; weights are non-negative and sum to 1.
pub type Stencil8 = [(u32, f32); 8];

/// `(lower index, upper index, fraction)` along one axis for grid coordinate `g`.
/// Written without `floor`/`rem_euclid`, which are library calls on baseline x86-64 and made
/// sampling several times slower: `as usize` truncates, which is the floor for `g ≥ 0`.
#[inline(always)]
fn axis_coord(g: f32, n_faces: usize, n_cells: usize, periodic: bool) -> (usize, usize, f32) {
    if periodic {
        let n = n_cells as f32;
        let g = if g.is_finite() { g } else { 0.0 };
        // Wrap into [0, n): one or two corrections cover any point a step can reach; far-away
        // points fall back to the exact (slow) remainder.
        let mut g = if g >= 0.0 && g < n {
            g
        } else if g < 0.0 && g >= -n {
            g + n
        } else if g >= n && g < 2.0 * n {
            g - n
        } else {
            g.rem_euclid(n)
        };
        if g >= n {
            g = 0.0;
        }
        let i0 = (g as usize).min(n_cells - 1);
        let t = g - i0 as f32;
        let i1 = if i0 + 1 == n_cells { 0 } else { i0 + 1 };
        (i0, i1, t)
    } else {
        if n_faces == 1 {
            return (0, 0, 0.0);
        }
        let max = (n_faces - 1) as f32;
        // `max`/`min` return the non-NaN operand: NaN lands on 0, branch-free.
        let g = g.max(0.0).min(max);
        // SAFETY: `g` is finite and in [0, n_faces − 1], which fits an i32 for any grid we hold.
        let i0 = (unsafe { g.to_int_unchecked::<i32>() } as usize).min(n_faces - 2);
        (i0, i0 + 1, g - i0 as f32)
    }
}

/// The trilinear stencil of face component `axis` at world position `pos` (m).
#[inline]
pub fn trilinear_stencil(dims: &GridDims, axis: usize, pos: [f32; 3], periodic: [bool; 3]) -> Stencil8 {
    let s = dims.face_shape(axis);
    let inv = 1.0 / dims.dx;
    let mut c = [(0usize, 0usize, 0.0f32); 3];
    for b in 0..3 {
        let g = if b == axis { pos[b] * inv } else { pos[b] * inv - 0.5 };
        c[b] = axis_coord(g, s[b], dims.n[b], periodic[b]);
    }
    let (sx, sxy) = (s[0], s[0] * s[1]);
    let mut out = [(0u32, 0.0f32); 8];
    let mut q = 0;
    for dk in 0..2 {
        let (k, wk) = if dk == 0 {
            (c[2].0, 1.0 - c[2].2)
        } else {
            (c[2].1, c[2].2)
        };
        for dj in 0..2 {
            let (j, wj) = if dj == 0 {
                (c[1].0, 1.0 - c[1].2)
            } else {
                (c[1].1, c[1].2)
            };
            for di in 0..2 {
                let (i, wi) = if di == 0 {
                    (c[0].0, 1.0 - c[0].2)
                } else {
                    (c[0].1, c[0].2)
                };
                out[q] = ((i + sx * j + sxy * k) as u32, wi * wj * wk);
                q += 1;
            }
        }
    }
    out
}

/// `[min, max]` of the stencil's `old` values, `Σ w·q` (from 0, in the stencil's order) and
/// `Σ w·old` (an iterator's sum): the departure-stencil bounds and sums of MacCormack and BFECC.
#[inline]
pub(crate) fn stencil_bounds_and_sums(st: &Stencil8, old: &[f32], q: &[f32]) -> [f32; 4] {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    let mut sl = 0.0f32;
    for &(n, w) in st {
        let v = old[n as usize];
        lo = lo.min(v);
        hi = hi.max(v);
        sl += w * q[n as usize];
    }
    [lo, hi, sl, st.iter().map(|&(n, w)| w * old[n as usize]).sum()]
}

/// Interpolate one face component at `pos` (the same weights as [`trilinear_stencil`]).
#[inline]
pub fn sample_face(field: &[f32], dims: &GridDims, axis: usize, pos: [f32; 3], periodic: [bool; 3]) -> f32 {
    let inv = 1.0 / dims.dx;
    let s = dims.face_shape(axis);
    let mut c = [(0usize, 0usize, 0.0f32); 3];
    for b in 0..3 {
        let g = if b == axis { pos[b] * inv } else { pos[b] * inv - 0.5 };
        c[b] = axis_coord(g, s[b], dims.n[b], periodic[b]);
    }
    let (sx, sxy) = (s[0], s[0] * s[1]);
    assert_eq!(
        field.len(),
        sxy * s[2],
        "sample_face: field length does not match the grid"
    );
    trilinear(field, c, sx, sxy)
}

/// Trilinear combination of the eight values of `f` around the per-axis `(lower, upper,
/// fraction)` coordinates `c` (x-stride 1, y-stride `sx`, z-stride `sxy`).
#[inline(always)]
fn trilinear(f: &[f32], c: [(usize, usize, f32); 3], sx: usize, sxy: usize) -> f32 {
    let (j0, j1, k0, k1) = (c[1].0 * sx, c[1].1 * sx, c[2].0 * sxy, c[2].1 * sxy);
    let (tx, ty, tz) = (c[0].2, c[1].2, c[2].2);
    debug_assert!(c[0].0.max(c[0].1) + j0.max(j1) + k0.max(k1) < f.len());
    // SAFETY: `axis_coord` clamps (or wraps) every index into its axis's range and the caller
    // checked that `f` holds the whole face grid, so every index below is < f.len().
    let at = |q: usize| unsafe { *f.get_unchecked(q) };
    let lerp = |row: usize| {
        let a = at(row + c[0].0);
        a + tx * (at(row + c[0].1) - a)
    };
    let (a00, a10) = (lerp(j0 + k0), lerp(j1 + k0));
    let (a01, a11) = (lerp(j0 + k1), lerp(j1 + k1));
    let y0 = a00 + ty * (a10 - a00);
    let y1 = a01 + ty * (a11 - a01);
    y0 + tz * (y1 - y0)
}

/// Interpolate the full velocity vector (m/s) at `x`: the trilinear stencil of each component,
/// with the face and cell-centre coordinates of each axis computed once for all three.
#[inline]
pub fn sample_velocity(vel: &MacVelocity, x: [f32; 3], periodic: [bool; 3]) -> [f32; 3] {
    let d = &vel.dims;
    let inv = 1.0 / d.dx;
    let mut face = [(0usize, 0usize, 0.0f32); 3];
    let mut centre = [(0usize, 0usize, 0.0f32); 3];
    for b in 0..3 {
        let g = x[b] * inv;
        face[b] = axis_coord(g, d.n[b] + 1, d.n[b], periodic[b]);
        centre[b] = axis_coord(g - 0.5, d.n[b], d.n[b], periodic[b]);
    }
    let mut out = [0.0f32; 3];
    for a in 0..3 {
        let c = [
            if a == 0 { face[0] } else { centre[0] },
            if a == 1 { face[1] } else { centre[1] },
            if a == 2 { face[2] } else { centre[2] },
        ];
        let sx = d.n[0] + usize::from(a == 0);
        let sxy = sx * (d.n[1] + usize::from(a == 1));
        let f = &vel.c[a];
        assert_eq!(
            f.len(),
            sxy * (d.n[2] + usize::from(a == 2)),
            "sample_velocity: component {a} length"
        );
        out[a] = trilinear(f, c, sx, sxy);
    }
    out
}

/// A velocity sampler set up once per stage: with no periodic axis and at least two cells along
/// every axis (the common case) it takes a lean path whose eight corners are a base index plus
/// constant strides, with every table (strides, clamps, `1/dx`) precomputed; otherwise it defers
/// to [`sample_velocity`]. Both give the same trilinear interpolation. Eight points at a time
/// take AVX2 on either, periodic axes wrapped per lane, wherever every axis has two cells.
#[derive(Clone, Copy)]
pub struct VelocitySampler<'a> {
    vel: &'a MacVelocity,
    periodic: [bool; 3],
    fast: bool,
    inv_dx: f32,
    /// Per axis: largest face coordinate `n` and largest cell-centre coordinate `n − 1`.
    face_max: [f32; 3],
    centre_max: [f32; 3],
    n: [usize; 3],
    /// Eight points at once may take AVX2 (detected at run time; ≥ 2 cells per axis, the
    /// grid's faces must fit i32 indices).
    avx2: bool,
}

impl<'a> VelocitySampler<'a> {
    /// A sampler of `vel`, wrapping on the `periodic` axes.
    pub fn new(vel: &'a MacVelocity, periodic: [bool; 3]) -> Self {
        let d = vel.dims;
        for a in 0..3 {
            assert_eq!(vel.c[a].len(), d.faces(a), "VelocitySampler: component {a} length");
        }
        Self {
            vel,
            periodic,
            fast: periodic == [false; 3] && d.n.iter().all(|&n| n >= 2),
            inv_dx: 1.0 / d.dx,
            face_max: d.n.map(|n| n as f32),
            centre_max: d.n.map(|n| (n - 1) as f32),
            n: d.n,
            avx2: avx2_available() && d.n.iter().all(|&n| n >= 2) && (0..3).all(|a| d.faces(a) < i32::MAX as usize / 2),
        }
    }

    /// Eight points at once: the same values as eight calls of [`Self::sample`], bitwise (every
    /// lane performs the scalar operations in the same order, with no fused multiply–add), with
    /// AVX2 gathers where the CPU has them.
    #[inline]
    pub fn sample8(&self, x: &[[f32; 3]; 8]) -> [[f32; 3]; 8] {
        #[cfg(target_arch = "x86_64")]
        if self.simd8() {
            // SAFETY: AVX2 was detected at run time and `simd8` gives the layout `sample8_avx2` needs.
            return unsafe { self.sample8_avx2(x) };
        }
        x.map(|p| self.sample(p))
    }

    /// Component `axis` at eight points (the same values as eight calls of [`Self::component`]).
    #[inline]
    pub fn component8(&self, axis: usize, x: &[[f32; 3]; 8]) -> [f32; 8] {
        #[cfg(target_arch = "x86_64")]
        if self.simd8() {
            // SAFETY: as in `sample8`.
            return unsafe { self.component8_avx2(axis, x) };
        }
        x.map(|p| self.component(axis, p))
    }

    /// Cell size (m).
    #[inline]
    pub fn dx(&self) -> f32 {
        self.vel.dims.dx
    }

    /// Whether the eight-lane AVX2 paths run (`Self::backtrace_row8`; AVX2 detected, ≥ 2 cells
    /// per axis, periodic or not).
    #[inline]
    pub fn simd8(&self) -> bool {
        cfg!(target_arch = "x86_64") && self.avx2
    }

    /// The first `out.len()` (a multiple of 8) faces of `row` advected semi-Lagrangian through
    /// this field over `dt`: each face's RK2 backtrace `x − dt·u(x − ½dt·u1)`, then component
    /// `row.axis` of `q` sampled there with `interp`; fixed faces keep `row.qa`. Eight faces at a
    /// time with AVX2, the same operations as the one-face path (`face_pos`, midpoint, departure
    /// point, the sampler; no fused multiply–adds), so the same values, bitwise. Returns false,
    /// `out` untouched, where the CPU or either sampler's layout does not allow it
    /// ([`Self::simd8`]).
    pub fn backtrace_row8(&self, q: &VelocitySampler, row: &FaceRow, dt: f32, interp: Interp, out: &mut [f32]) -> bool {
        assert_eq!(out.len() % 8, 0, "backtrace_row8: a multiple of eight faces");
        let n = out.len();
        #[cfg(target_arch = "x86_64")]
        if self.simd8() && q.simd8() && row.u1.len() >= n && row.qa.len() >= n && row.fixed.len() >= n {
            // SAFETY: `simd8` says AVX2 is there and both samplers have ≥ 2 cells per axis and
            // checked component lengths; the row slices cover `out`.
            unsafe { backtrace_row8_avx2(self, q, row, dt, interp, out) };
            return true;
        }
        false
    }

    /// For the first `out.len()` (a multiple of 8) faces of row `(j, k)` of component `axis`: the
    /// RK2 backtrace through this field from the face centre over `dt` (the velocity sampled
    /// there), and the trilinear stencil of component `axis` of `old` at the departure point
    /// ([`trilinear_stencil`]): per face `[min, max]` of its eight `old` values, `Σ w·phi`
    /// (summed from 0 in the stencil's order) and `Σ w·old` (an iterator's sum), the values of
    /// the one-face path, bitwise. Returns false, `out` untouched, where the CPU or either
    /// sampler's layout does not allow it ([`Self::simd8`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn departure_stencils_row8(
        &self,
        old: &VelocitySampler,
        phi: &[f32],
        axis: usize,
        j: usize,
        k: usize,
        dt: f32,
        out: &mut [[f32; 4]],
    ) -> bool {
        debug_assert_eq!(out.len() % 8, 0);
        #[cfg(target_arch = "x86_64")]
        if self.simd8() && old.simd8() && phi.len() == old.vel.c[axis].len() {
            // SAFETY: `simd8` says AVX2 is there and both samplers have ≥ 2 cells per axis; `phi`
            // has the component's shape.
            unsafe { avx2::departure_stencils_row8_avx2(self, old, phi, axis, j, k, dt, out) };
            return true;
        }
        false
    }

    /// The velocity (m/s) at `x` (m).
    #[inline(always)]
    pub fn sample(&self, x: [f32; 3]) -> [f32; 3] {
        if !self.fast {
            return sample_velocity(self.vel, x, self.periodic);
        }
        let [n0, n1, _] = self.n;
        let mut fi = [0usize; 3];
        let mut ft = [0.0f32; 3];
        let mut ci = [0usize; 3];
        let mut ct = [0.0f32; 3];
        for b in 0..3 {
            let g = x[b] * self.inv_dx;
            (fi[b], ft[b]) = coord(g, self.face_max[b], self.centre_max[b]);
            (ci[b], ct[b]) = coord(g - 0.5, self.centre_max[b], self.centre_max[b] - 1.0);
        }
        let c = &self.vel.c;
        let (su, sv, sw) = (n0 + 1, n0, n0);
        let u = tri(
            &c[0],
            fi[0] + su * (ci[1] + n1 * ci[2]),
            su,
            su * n1,
            [ft[0], ct[1], ct[2]],
        );
        let v = tri(
            &c[1],
            ci[0] + sv * (fi[1] + (n1 + 1) * ci[2]),
            sv,
            sv * (n1 + 1),
            [ct[0], ft[1], ct[2]],
        );
        let w = tri(
            &c[2],
            ci[0] + sw * (ci[1] + n1 * fi[2]),
            sw,
            sw * n1,
            [ct[0], ct[1], ft[2]],
        );
        [u, v, w]
    }

    /// Component `axis` alone at `x` (the same value as `sample(x)[axis]`).
    #[inline(always)]
    pub fn component(&self, axis: usize, x: [f32; 3]) -> f32 {
        if !self.fast {
            return sample_face(&self.vel.c[axis], &self.vel.dims, axis, x, self.periodic);
        }
        let [n0, n1, _] = self.n;
        let mut i = [0usize; 3];
        let mut t = [0.0f32; 3];
        for b in 0..3 {
            let g = x[b] * self.inv_dx;
            (i[b], t[b]) = if b == axis {
                coord(g, self.face_max[b], self.centre_max[b])
            } else {
                coord(g - 0.5, self.centre_max[b], self.centre_max[b] - 1.0)
            };
        }
        let sx = n0 + usize::from(axis == 0);
        let sxy = sx * (n1 + usize::from(axis == 1));
        tri(&self.vel.c[axis], i[0] + sx * i[1] + sxy * i[2], sx, sxy, t)
    }
}

/// Whether the CPU running this has AVX2 (checked once, cached by the standard library).
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `(index, fraction)` of grid coordinate `g` clamped to `[0, max]`, the index at most `imax`.
/// Written as selects so that they compile to single maxss/minss (NaN fails the comparison and
/// lands on 0). The clamped value is finite and small, so the unchecked conversion is exact;
/// for g ≥ 0, trunc(min(g, imax)) = min(⌊g⌋, imax).
#[inline(always)]
fn coord(g: f32, max: f32, imax: f32) -> (usize, f32) {
    let g = if g > 0.0 { g } else { 0.0 };
    let g = if g < max { g } else { max };
    let gi = if g < imax { g } else { imax };
    // SAFETY: gi is finite and in [0, imax] (a grid index), well inside i32.
    let i = unsafe { gi.to_int_unchecked::<i32>() };
    (i as usize, g - i as f32)
}

/// Trilinear interpolation of `f` from corner `base` with strides 1, `sx`, `sxy` and fractions `t`.
#[inline(always)]
fn tri(f: &[f32], base: usize, sx: usize, sxy: usize, t: [f32; 3]) -> f32 {
    debug_assert!(base + 1 + sx + sxy < f.len());
    // SAFETY: callers clamp every coordinate so that `base + 1 + sx + sxy` is the last corner
    // and lies inside the component (checked against the grid in `VelocitySampler::new`).
    let at = |q: usize| unsafe { *f.get_unchecked(q) };
    let lerp = |q: usize| {
        let a = at(q);
        a + t[0] * (at(q + 1) - a)
    };
    let (p01, p10) = (base + sx, base + sxy);
    let p11 = p10 + sx;
    let y0 = {
        let a = lerp(base);
        a + t[1] * (lerp(p01) - a)
    };
    let y1 = {
        let a = lerp(p10);
        a + t[1] * (lerp(p11) - a)
    };
    y0 + t[2] * (y1 - y0)
}

/// The velocity at the centre of every face of the row `(j, k)` of component `axis` (the faces
/// along x) — what [`sample_velocity`] gives there — into `out` (resized to the row's length),
/// from the face grid directly: the face's own value, and for each other component `b` the mean
/// of the four `b`-faces around it (indices `idx[axis]−1, idx[axis]` along `axis`, `idx[b],
/// idx[b]+1` along `b`), read as contiguous slices. Faces on a domain side along `axis`, and faces
/// next to the wrap of a periodic axis (where the sampler folds the last b-face row onto face 0),
/// take [`sample_velocity`].
pub fn face_velocity_row(
    vel: &MacVelocity,
    axis: usize,
    j: usize,
    k: usize,
    periodic: [bool; 3],
    out: &mut Vec<[f32; 3]>,
) {
    let d = &vel.dims;
    let s = d.face_shape(axis);
    let n0 = d.n[0];
    out.clear();
    out.resize(s[0], [0.0; 3]);
    let own = &vel.c[axis][d.face(axis, 0, j, k)..][..s[0]];
    // Row-level conditions of the fast path (`face_velocity`'s fallbacks).
    let along = [0, j, k][axis];
    let row_ok = (axis == 0 || (along >= 1 && along < d.n[axis]))
        && !(axis != 1 && periodic[1] && j + 1 == d.n[1])
        && !(axis != 2 && periodic[2] && k + 1 == d.n[2]);
    let fast = |i: usize| row_ok && (axis != 0 || (i >= 1 && i < n0)) && !(axis != 0 && periodic[0] && i + 1 == n0);
    for (i, o) in out.iter_mut().enumerate() {
        o[axis] = own[i];
    }
    for b in (0..3).filter(|&b| b != axis) {
        let sb = d.face_shape(b);
        let stride = [1, sb[0], sb[0] * sb[1]];
        let (sa, sbb) = (stride[axis], stride[b]);
        if !row_ok {
            break;
        }
        // Flat index of face (i = 0) of the "lower" b-face of this row, shifted back along axis.
        let (lj, lk) = match axis {
            0 => (j, k),
            1 => (j - 1, k),
            _ => (j, k - 1),
        };
        let base = d.face(b, 0, lj, lk);
        let f = &vel.c[b];
        let (lo_i, hi_i) = if axis == 0 { (1, n0) } else { (0, s[0]) };
        let shift = usize::from(axis == 0);
        let need = base + (hi_i - shift).saturating_sub(1) + sa + sbb;
        assert!(need < f.len(), "face_velocity_row: index out of range");
        for i in lo_i..hi_i {
            let q = base + i - shift;
            out[i][b] = 0.25 * ((f[q] + f[q + sa]) + (f[q + sbb] + f[q + sa + sbb]));
        }
    }
    for (i, o) in out.iter_mut().enumerate() {
        if !fast(i) {
            *o = sample_velocity(vel, d.face_pos(axis, i, j, k), periodic);
        }
    }
}

/// Add `value·weight` onto the faces of the stencil of `pos` (the adjoint of [`sample_face`]).
#[inline]
pub fn spread_face(field: &mut [f32], dims: &GridDims, axis: usize, pos: [f32; 3], periodic: [bool; 3], value: f32) {
    for (i, w) in trilinear_stencil(dims, axis, pos, periodic) {
        field[i as usize] += w * value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_for_linear_fields() {
        let d = GridDims::new(6, 5, 4, 0.1);
        let mut v = MacVelocity::zeros(d);
        v.fill_with(|a, p| 1.0 + (a as f32 + 1.0) * p[0] - 2.0 * p[1] + 0.5 * p[2]);
        for &p in &[[0.23f32, 0.31, 0.17], [0.05, 0.07, 0.26], [0.51, 0.44, 0.06]] {
            for a in 0..3 {
                let exact = 1.0 + (a as f32 + 1.0) * p[0] - 2.0 * p[1] + 0.5 * p[2];
                let got = sample_face(&v.c[a], &d, a, p, [false; 3]);
                assert!((got - exact).abs() < 1e-5, "axis {a} at {p:?}: {got} vs {exact}");
            }
        }
    }

    #[test]
    fn fast_samplers_agree_with_the_stencil() {
        let d = GridDims::new(7, 5, 4, 0.1);
        let mut v = MacVelocity::zeros(d);
        v.fill_with(|a, p| (3.0 * p[0] + a as f32).sin() * (5.0 * p[1]).cos() + p[2] * p[2]);
        for periodic in [[false; 3], [true, false, true], [true; 3]] {
            for &p in &[
                [0.23f32, 0.31, 0.17],
                [-0.05, 0.57, 0.26],
                [0.71, 0.04, 0.45],
                [0.695, 0.25, 0.39],
            ] {
                let fast = sample_velocity(&v, p, periodic);
                for a in 0..3 {
                    let slow: f32 = trilinear_stencil(&d, a, p, periodic)
                        .iter()
                        .map(|&(i, w)| w * v.c[a][i as usize])
                        .sum();
                    assert!(
                        (fast[a] - slow).abs() < 1e-5,
                        "{a} {p:?} {periodic:?}: {} vs {slow}",
                        fast[a]
                    );
                    assert!((sample_face(&v.c[a], &d, a, p, periodic) - slow).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn velocity_sampler_equals_sample_velocity() {
        for dims in [GridDims::new(7, 5, 4, 0.1), GridDims::new(6, 5, 1, 0.1)] {
            let mut v = MacVelocity::zeros(dims);
            v.fill_with(|a, p| (3.0 * p[0] + a as f32).sin() * (5.0 * p[1]).cos() + p[2] * p[2]);
            for periodic in [[false; 3], [true, false, true]] {
                let s = VelocitySampler::new(&v, periodic);
                for &p in &[
                    [0.23f32, 0.31, 0.17],
                    [-0.05, 0.57, 0.26],
                    [0.71, 0.04, 0.45],
                    [0.695, 0.25, 0.39],
                    [0.0, 0.0, 0.0],
                    [0.7, 0.5, 0.4],
                    [f32::NAN, 0.2, 0.1],
                ] {
                    let (a, b) = (s.sample(p), sample_velocity(&v, p, periodic));
                    for c in 0..3 {
                        assert_eq!(s.component(c, p).to_bits(), a[c].to_bits(), "component {c} at {p:?}");
                    }
                    for c in 0..3 {
                        assert!(
                            (a[c] - b[c]).abs() < 1e-6,
                            "{p:?} {periodic:?} comp {c}: {} vs {}",
                            a[c],
                            b[c]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn eight_at_once_equals_one_at_a_time_bitwise() {
        let dims = GridDims::new(9, 7, 6, 0.1);
        let mut v = MacVelocity::zeros(dims);
        v.fill_with(|a, p| (3.0 * p[0] + a as f32).sin() * (5.0 * p[1]).cos() + p[2] * p[2]);
        let s = VelocitySampler::new(&v, [false; 3]);
        let mut seed = 12345u32;
        let mut next = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 * 1.2 - 0.1
        };
        // Rounds 50 on: eight points one cell apart along x (the corners of a row loaded as
        // consecutive values where they stay off the clamped ends, gathered where they reach them).
        for round in 0..70 {
            let mut pts: [[f32; 3]; 8] = if round < 50 {
                std::array::from_fn(|_| [next(), next(), next()])
            } else {
                let (x0, y, z) = (0.01 * (round - 50) as f32 - 0.03, next(), next());
                std::array::from_fn(|l| [x0 + 0.1 * l as f32, y, z])
            };
            if round == 0 {
                pts[3] = [f32::NAN, 0.2, f32::INFINITY];
                pts[5] = [0.9, 0.7, 0.6]; // the far corner
                pts[6] = [0.0, 0.0, 0.0];
            }
            let batch = s.sample8(&pts);
            for (k, p) in pts.iter().enumerate() {
                assert_eq!(batch[k].map(f32::to_bits), s.sample(*p).map(f32::to_bits), "{p:?}");
            }
            for axis in 0..3 {
                let comp = s.component8(axis, &pts);
                for (k, p) in pts.iter().enumerate() {
                    assert_eq!(comp[k].to_bits(), s.component(axis, *p).to_bits(), "{axis} {p:?}");
                }
            }
        }
    }

    #[test]
    fn face_velocity_equals_sampling_at_the_face() {
        let d = GridDims::new(6, 5, 4, 0.1);
        let mut v = MacVelocity::zeros(d);
        v.fill_with(|a, p| (3.0 * p[0] + a as f32).sin() * (5.0 * p[1]).cos() + p[2] * p[2]);
        for periodic in [[false; 3], [true, false, false], [true, true, true]] {
            for a in 0..3 {
                let s = d.face_shape(a);
                for k in 0..s[2] {
                    for j in 0..s[1] {
                        for i in 0..s[0] {
                            let x = d.face_pos(a, i, j, k);
                            let exact = sample_velocity(&v, x, periodic);
                            let mut row = Vec::new();
                            face_velocity_row(&v, a, j, k, periodic, &mut row);
                            for b in 0..3 {
                                assert!((row[i][b] - exact[b]).abs() < 1e-6, "row {a} {i} {j} {k} comp {b}");
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn spreading_is_the_adjoint_of_interpolation() {
        // <S f, g> == f · <I g> for random g and a point force f, periodic or not.
        let d = GridDims::new(5, 4, 3, 0.2);
        for periodic in [[false; 3], [true, false, true]] {
            let g: Vec<f32> = (0..d.faces(1)).map(|i| ((i * 7919) % 101) as f32 * 0.01).collect();
            let p = [0.93f32, 0.11, 0.57];
            let mut s = vec![0.0f32; d.faces(1)];
            spread_face(&mut s, &d, 1, p, periodic, 2.5);
            let lhs: f64 = s.iter().zip(&g).map(|(a, b)| (*a as f64) * (*b as f64)).sum();
            let rhs = 2.5 * sample_face(&g, &d, 1, p, periodic) as f64;
            assert!((lhs - rhs).abs() < 1e-5, "{lhs} vs {rhs}");
            let total: f32 = s.iter().sum();
            assert!((total - 2.5).abs() < 1e-5);
        }
    }
}
