//! The eight-lane AVX2 trilinear sampler on grids with periodic axes. On a periodic axis of `n`
//! cells a point's lattice coordinate wraps into `[0, n)` and a stencil that straddles the seam
//! takes its upper node from the other side (index `n − 1` next to `0`; the duplicate face `n`
//! folds onto face 0), so the corners are no longer a base index plus constant strides: each
//! lane carries its own lower and upper index per axis ([`Lat8`]), the four (y, z) corner rows
//! are offsets per lane, and the x-pairs are read as neighbouring values where no lane wraps
//! along x, gathered one by one where one does. The wrap performs the one-point path's selects
//! ([`super::axis_coord`]) in every lane, so the values are those of
//! [`super::sample_velocity`] and [`super::sample_face`], bitwise. A lane more than one period
//! outside the box, which the one-point path wraps with an exact remainder, sends its batch of
//! eight down the one-point path.
#![cfg(target_arch = "x86_64")]

use super::VelocitySampler;
use std::arch::x86_64::*;

/// The lower and upper lattice index and the fraction between them of eight coordinates along
/// one axis.
#[derive(Clone, Copy)]
pub(super) struct Lat8 {
    pub(super) lo: __m256i,
    pub(super) hi: __m256i,
    pub(super) t: __m256,
}

/// Whether every lane of `m` (a comparison result) is set.
///
/// # Safety
/// The CPU must support AVX2.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn all8(m: __m256i) -> bool {
    _mm256_movemask_epi8(m) == -1
}

/// Lattice coordinates `g` on a bounded axis: clamped to `[0, max]`, the lower index at most
/// `imax`, the upper one above it (the selects of [`super::coord`]).
///
/// # Safety
/// The CPU must support AVX2.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn clamped8(g: __m256, max: f32, imax: f32) -> Lat8 {
    let g = _mm256_min_ps(_mm256_max_ps(g, _mm256_setzero_ps()), _mm256_set1_ps(max));
    let lo = _mm256_cvttps_epi32(_mm256_min_ps(g, _mm256_set1_ps(imax)));
    Lat8 {
        lo,
        hi: _mm256_add_epi32(lo, _mm256_set1_epi32(1)),
        t: _mm256_sub_ps(g, _mm256_cvtepi32_ps(lo)),
    }
}

/// The lanes of `g` with non-finite values replaced by 0, and the masks of the lanes in
/// `[0, n)` and in `[−n, 0)`; `None` if a lane lies outside `[−n, 2n)`.
///
/// # Safety
/// The CPU must support AVX2.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn one_period8(g: __m256, n: f32) -> Option<(__m256, __m256, __m256)> {
    let nv = _mm256_set1_ps(n);
    let zero = _mm256_setzero_ps();
    let abs = _mm256_andnot_ps(_mm256_set1_ps(-0.0), g);
    let g = _mm256_and_ps(g, _mm256_cmp_ps::<_CMP_LT_OQ>(abs, _mm256_set1_ps(f32::INFINITY)));
    let inside = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(g, zero), _mm256_cmp_ps::<_CMP_LT_OQ>(g, nv));
    let below = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_LT_OQ>(g, zero),
        _mm256_cmp_ps::<_CMP_GE_OQ>(g, _mm256_set1_ps(-n)),
    );
    let above = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_GE_OQ>(g, nv),
        _mm256_cmp_ps::<_CMP_LT_OQ>(g, _mm256_set1_ps(2.0 * n)),
    );
    let covered = _mm256_or_ps(inside, _mm256_or_ps(below, above));
    (_mm256_movemask_ps(covered) == 0xFF).then_some((g, inside, below))
}

/// Lattice coordinates `g` on a periodic axis of `n` cells, as [`super::axis_coord`] wraps
/// them: into `[0, n)` by adding or subtracting `n` (a sum that rounds up to `n` lands on 0),
/// the upper index of cell `n − 1` is 0. `None` if a lane lies more than a period outside.
///
/// # Safety
/// The CPU must support AVX2.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn wrapped8(g: __m256, n: usize) -> Option<Lat8> {
    let nv = _mm256_set1_ps(n as f32);
    let (g, inside, below) = one_period8(g, n as f32)?;
    let g = _mm256_blendv_ps(
        _mm256_blendv_ps(_mm256_sub_ps(g, nv), _mm256_add_ps(g, nv), below),
        g,
        inside,
    );
    let g = _mm256_andnot_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(g, nv), g);
    let ni = _mm256_set1_epi32(n as i32);
    let lo = _mm256_min_epi32(_mm256_cvttps_epi32(g), _mm256_sub_epi32(ni, _mm256_set1_epi32(1)));
    let up = _mm256_add_epi32(lo, _mm256_set1_epi32(1));
    Some(Lat8 {
        lo,
        hi: _mm256_andnot_si256(_mm256_cmpeq_epi32(up, ni), up),
        t: _mm256_sub_ps(g, _mm256_cvtepi32_ps(lo)),
    })
}

/// The two neighbours `f[q]`, `f[q + 1]` of each lane's index `q`, in one 8-byte gather element
/// per lane (half the gathered elements of two 4-byte gathers), split into the lower and upper
/// values in lane order.
///
/// # Safety
/// The CPU must support AVX2 and every `q + 1` must lie inside the slice `p` points into.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn pairs8(p: *const f32, idx: __m256i) -> (__m256, __m256) {
    let lo = _mm256_i32gather_pd::<4>(p as *const f64, _mm256_castsi256_si128(idx));
    let hi = _mm256_i32gather_pd::<4>(p as *const f64, _mm256_extracti128_si256::<1>(idx));
    let (lo, hi) = (_mm256_castpd_ps(lo), _mm256_castpd_ps(hi));
    // [a0 a1 a4 a5 | a2 a3 a6 a7] and the same for b, then 64-bit blocks back in lane order.
    let a = _mm256_castps_pd(_mm256_shuffle_ps::<0b10_00_10_00>(lo, hi));
    let b = _mm256_castps_pd(_mm256_shuffle_ps::<0b11_01_11_01>(lo, hi));
    (
        _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(a)),
        _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(b)),
    )
}

/// Whether the eight indices are consecutive, `idx[l] = idx[0] + l`.
///
/// # Safety
/// The CPU must support AVX2.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn consecutive8(idx: __m256i) -> bool {
    let first = _mm256_broadcastd_epi32(_mm256_castsi256_si128(idx));
    all8(_mm256_cmpeq_epi32(
        idx,
        _mm256_add_epi32(first, _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)),
    ))
}

/// The trilinear value of `f` from the x-coordinates `x` and the offsets of the four corner rows
/// `rows` (y-lower z-lower, y-upper z-lower, y-lower z-upper, y-upper z-upper), the fractions `t`:
/// lerps along x, then y, then z, as [`super::trilinear`].
///
/// # Safety
/// The CPU must support AVX2 and every `row + x.lo`, `row + x.hi` must lie inside `f`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn tri8_rows(f: &[f32], x: Lat8, rows: [__m256i; 4], t: [__m256; 3]) -> __m256 {
    let p = f.as_ptr();
    let lerp = |a: __m256, b: __m256, t: __m256| _mm256_add_ps(a, _mm256_mul_ps(t, _mm256_sub_ps(b, a)));
    let adjacent = all8(_mm256_cmpeq_epi32(x.hi, _mm256_add_epi32(x.lo, _mm256_set1_epi32(1))));
    let x_lerp = |row: __m256i| {
        let lo = _mm256_add_epi32(row, x.lo);
        let (a, b) = if !adjacent {
            let hi = _mm256_add_epi32(row, x.hi);
            (_mm256_i32gather_ps::<4>(p, lo), _mm256_i32gather_ps::<4>(p, hi))
        } else if consecutive8(lo) {
            let q = p.add(_mm256_cvtsi256_si32(lo) as usize);
            (_mm256_loadu_ps(q), _mm256_loadu_ps(q.add(1)))
        } else {
            pairs8(p, lo)
        };
        lerp(a, b, t[0])
    };
    let y0 = lerp(x_lerp(rows[0]), x_lerp(rows[1]), t[1]);
    let y1 = lerp(x_lerp(rows[2]), x_lerp(rows[3]), t[1]);
    lerp(y0, y1, t[2])
}

/// The face and cell-centre lattice coordinates of eight points.
pub(super) type Lattice8 = ([Lat8; 3], [Lat8; 3]);

impl VelocitySampler<'_> {
    /// The face and cell-centre coordinates of eight points (`x[b]`: their b-coordinates in
    /// lanes) along every axis: wrapped on periodic axes, clamped on the others. `None` if a
    /// lane lies more than a period outside a periodic axis.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn lattice8(&self, x: [__m256; 3]) -> Option<Lattice8> {
        let lat = Lat8 {
            lo: _mm256_setzero_si256(),
            hi: _mm256_setzero_si256(),
            t: _mm256_setzero_ps(),
        };
        let (mut face, mut centre) = ([lat; 3], [lat; 3]);
        for b in 0..3 {
            let g = _mm256_mul_ps(x[b], _mm256_set1_ps(self.inv_dx));
            let gc = _mm256_sub_ps(g, _mm256_set1_ps(0.5));
            if self.periodic[b] {
                face[b] = wrapped8(g, self.n[b])?;
                centre[b] = wrapped8(gc, self.n[b])?;
            } else {
                face[b] = clamped8(g, self.face_max[b], self.centre_max[b]);
                centre[b] = clamped8(gc, self.centre_max[b], self.centre_max[b] - 1.0);
            }
        }
        Some((face, centre))
    }

    /// Component `axis` at eight points from their lattice coordinates.
    ///
    /// # Safety
    /// The CPU must support AVX2, the sampler must report [`VelocitySampler::simd8`] and `lat`
    /// must come from [`Self::lattice8`].
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn component8_lattice(&self, axis: usize, lat: &Lattice8) -> __m256 {
        let (face, centre) = lat;
        let pick = |b: usize| if b == axis { face[b] } else { centre[b] };
        let (lx, ly, lz) = (pick(0), pick(1), pick(2));
        let [n0, n1, _] = self.n;
        let sx = n0 + usize::from(axis == 0);
        let sxy = sx * (n1 + usize::from(axis == 1));
        let row = |j: __m256i, k: __m256i| {
            _mm256_add_epi32(
                _mm256_mullo_epi32(j, _mm256_set1_epi32(sx as i32)),
                _mm256_mullo_epi32(k, _mm256_set1_epi32(sxy as i32)),
            )
        };
        let rows = [
            row(ly.lo, lz.lo),
            row(ly.hi, lz.lo),
            row(ly.lo, lz.hi),
            row(ly.hi, lz.hi),
        ];
        tri8_rows(&self.vel.c[axis], lx, rows, [lx.t, ly.t, lz.t])
    }

    /// The velocity at eight points on a grid with periodic axes (the values of
    /// [`Self::sample`], bitwise).
    ///
    /// # Safety
    /// The CPU must support AVX2 and the sampler must report [`VelocitySampler::simd8`].
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sample8_periodic(&self, x: [__m256; 3]) -> [__m256; 3] {
        match self.lattice8(x) {
            Some(lat) => std::array::from_fn(|a| self.component8_lattice(a, &lat)),
            None => {
                let v = one_by_one8(x, |p| self.sample(p));
                std::array::from_fn(|a| _mm256_loadu_ps(v[a].as_ptr()))
            }
        }
    }

    /// Component `axis` at eight points on a grid with periodic axes (the values of
    /// [`Self::component`], bitwise).
    ///
    /// # Safety
    /// As [`Self::sample8_periodic`].
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn component8_periodic(&self, axis: usize, x: [__m256; 3]) -> __m256 {
        match self.lattice8(x) {
            Some(lat) => self.component8_lattice(axis, &lat),
            None => _mm256_loadu_ps(one_by_one8(x, |p| [self.component(axis, p)])[0].as_ptr()),
        }
    }
}

/// `f` at each of eight points (their coordinates in lanes), one at a time: output `c` of point
/// `l` in `out[c][l]`.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn one_by_one8<const C: usize>(x: [__m256; 3], f: impl Fn([f32; 3]) -> [f32; C]) -> [[f32; 8]; C] {
    let mut c = [[0.0f32; 8]; 3];
    for (o, v) in c.iter_mut().zip(x) {
        _mm256_storeu_ps(o.as_mut_ptr(), v);
    }
    let mut out = [[0.0f32; 8]; C];
    for l in 0..8 {
        for (o, v) in out.iter_mut().zip(f([c[0][l], c[1][l], c[2][l]])) {
            o[l] = v;
        }
    }
    out
}
