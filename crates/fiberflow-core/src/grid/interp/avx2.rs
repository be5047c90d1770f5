//! The AVX2 paths of the velocity sampler: eight points at a time with the coordinates in lanes,
//! gathers for the corner values, and the same scalar operations in every lane (no fused
//! multiply–adds), so that every result equals the one-point path bitwise. Reached only through
//! the safe methods of [`super::VelocitySampler`], after a run-time AVX2 check.
#![cfg(target_arch = "x86_64")]

use super::catmull_rom_avx2::cubic8_soa;
use super::periodic_avx2::{one_by_one8, pairs8, Lattice8};
use super::{stencil_bounds_and_sums, trilinear_stencil, FaceRow, Interp, VelocitySampler};

impl VelocitySampler<'_> {
    /// Face and cell-centre `(index, fraction)` vectors of eight points (`x[b]`: their
    /// b-coordinates in lanes) along every axis.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::type_complexity)]
    pub(super) unsafe fn coords8(
        &self,
        x: [std::arch::x86_64::__m256; 3],
    ) -> (
        [std::arch::x86_64::__m256i; 3],
        [std::arch::x86_64::__m256; 3],
        [std::arch::x86_64::__m256i; 3],
        [std::arch::x86_64::__m256; 3],
    ) {
        use std::arch::x86_64::*;
        let lane = |b: usize| x[b];
        let zero = _mm256_setzero_ps();
        // maxps(a, b) = a > b ? a : b and minps(a, b) = a < b ? a : b, as the scalar selects
        // (NaN goes to 0).
        let coord = |g: __m256, max: f32, imax: f32| {
            let g = _mm256_min_ps(_mm256_max_ps(g, zero), _mm256_set1_ps(max));
            let i = _mm256_cvttps_epi32(_mm256_min_ps(g, _mm256_set1_ps(imax)));
            (i, _mm256_sub_ps(g, _mm256_cvtepi32_ps(i)))
        };
        let mut fi = [_mm256_setzero_si256(); 3];
        let mut ft = [zero; 3];
        let mut ci = [_mm256_setzero_si256(); 3];
        let mut ct = [zero; 3];
        for b in 0..3 {
            let g = _mm256_mul_ps(lane(b), _mm256_set1_ps(self.inv_dx));
            (fi[b], ft[b]) = coord(g, self.face_max[b], self.centre_max[b]);
            let gc = _mm256_sub_ps(g, _mm256_set1_ps(0.5));
            (ci[b], ct[b]) = coord(gc, self.centre_max[b], self.centre_max[b] - 1.0);
        }
        (fi, ft, ci, ct)
    }

    /// # Safety
    /// As [`Self::sample8_avx2`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn component8_avx2(&self, axis: usize, x: &[[f32; 3]; 8]) -> [f32; 8] {
        use std::arch::x86_64::*;
        let r = self.component8_soa(axis, lanes8(x));
        let mut out = [0.0f32; 8];
        _mm256_storeu_ps(out.as_mut_ptr(), r);
        out
    }

    /// [`Self::component8`] with the points and the result in lanes.
    ///
    /// # Safety
    /// As [`Self::sample8_avx2`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn component8_soa(
        &self,
        axis: usize,
        x: [std::arch::x86_64::__m256; 3],
    ) -> std::arch::x86_64::__m256 {
        use std::arch::x86_64::*;
        if !self.fast {
            return self.component8_periodic(axis, x);
        }
        let [n0, n1, _] = self.n;
        let (fi, ft, ci, ct) = self.coords8(x);
        let pick = |b: usize| if b == axis { (fi[b], ft[b]) } else { (ci[b], ct[b]) };
        let ((i0, t0), (i1, t1), (i2, t2)) = (pick(0), pick(1), pick(2));
        let sx = n0 + usize::from(axis == 0);
        let sxy = sx * (n1 + usize::from(axis == 1));
        let base = _mm256_add_epi32(
            i0,
            _mm256_add_epi32(
                _mm256_mullo_epi32(i1, _mm256_set1_epi32(sx as i32)),
                _mm256_mullo_epi32(i2, _mm256_set1_epi32(sxy as i32)),
            ),
        );
        tri8(&self.vel.c[axis], base, sx, sxy, [t0, t1, t2])
    }

    /// # Safety
    /// The CPU must support AVX2, and the sampler must report [`Self::simd8`] (≥ 2 cells per
    /// axis, component lengths checked in `new`, indices within i32): the clamps and the periodic
    /// wraps then keep every gathered index inside its component.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sample8_avx2(&self, x: &[[f32; 3]; 8]) -> [[f32; 3]; 8] {
        use std::arch::x86_64::*;
        let [u, v, w] = self.sample8_soa(lanes8(x));
        let mut out = [[0.0f32; 8]; 3];
        _mm256_storeu_ps(out[0].as_mut_ptr(), u);
        _mm256_storeu_ps(out[1].as_mut_ptr(), v);
        _mm256_storeu_ps(out[2].as_mut_ptr(), w);
        std::array::from_fn(|k| [out[0][k], out[1][k], out[2][k]])
    }

    /// [`Self::sample8`] with the points and the velocity components in lanes.
    ///
    /// # Safety
    /// As [`Self::sample8_avx2`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sample8_soa(&self, x: [std::arch::x86_64::__m256; 3]) -> [std::arch::x86_64::__m256; 3] {
        use std::arch::x86_64::*;
        if !self.fast {
            return self.sample8_periodic(x);
        }
        let [n0, n1, _] = self.n;
        let (fi, ft, ci, ct) = self.coords8(x);
        let mul = |a: __m256i, k: usize| _mm256_mullo_epi32(a, _mm256_set1_epi32(k as i32));
        let add = _mm256_add_epi32;
        let tri = |f: &[f32], base: __m256i, sx: usize, sxy: usize, t: [__m256; 3]| tri8(f, base, sx, sxy, t);
        let c = &self.vel.c;
        let su = n0 + 1;
        let u = tri(
            &c[0],
            add(fi[0], mul(add(ci[1], mul(ci[2], n1)), su)),
            su,
            su * n1,
            [ft[0], ct[1], ct[2]],
        );
        let v = tri(
            &c[1],
            add(ci[0], mul(add(fi[1], mul(ci[2], n1 + 1)), n0)),
            n0,
            n0 * (n1 + 1),
            [ct[0], ft[1], ct[2]],
        );
        let w = tri(
            &c[2],
            add(ci[0], mul(add(ci[1], mul(fi[2], n1)), n0)),
            n0,
            n0 * n1,
            [ct[0], ct[1], ft[2]],
        );
        [u, v, w]
    }
}

/// The x, y and z coordinates of the first eight points of `p`, each in the lanes of one vector.
///
/// # Safety
/// The CPU must support AVX2; `p` must hold at least eight points.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn lanes8(p: &[[f32; 3]]) -> [std::arch::x86_64::__m256; 3] {
    use std::arch::x86_64::*;
    let f = p[..8].as_ptr() as *const f32;
    // The 24 values x0 y0 z0 x1 … z7 as three vectors; coordinate b of point l sits in vector
    // (3l + b) / 8. Two blends gather each coordinate's eight values into one vector (lane
    // order scrambled), one permutation puts them in point order.
    let (m0, m1, m2) = (
        _mm256_loadu_ps(f),
        _mm256_loadu_ps(f.add(8)),
        _mm256_loadu_ps(f.add(16)),
    );
    let x = _mm256_blend_ps::<0x24>(_mm256_blend_ps::<0x92>(m0, m1), m2);
    let y = _mm256_blend_ps::<0x49>(_mm256_blend_ps::<0x24>(m0, m1), m2);
    let z = _mm256_blend_ps::<0x92>(_mm256_blend_ps::<0x49>(m0, m1), m2);
    [
        _mm256_permutevar8x32_ps(x, _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5)),
        _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(1, 4, 7, 2, 5, 0, 3, 6)),
        _mm256_permutevar8x32_ps(z, _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7)),
    ]
}

/// [`super::tri`] for eight lanes: the corners of `f` at `base` + the corner strides, lerps in lane
/// order. Where the eight bases are consecutive (`base[l] = base[0] + l`, eight neighbouring
/// points in one x-row of cells, the common case of a backtrace), each row of corners is two
/// unaligned loads; otherwise gathers. The loaded values, and so the results, are the same.
///
/// # Safety
/// The CPU must support AVX2 and every corner index must lie inside `f`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn tri8(
    f: &[f32],
    base: std::arch::x86_64::__m256i,
    sx: usize,
    sxy: usize,
    t: [std::arch::x86_64::__m256; 3],
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let p = f.as_ptr();
    let lerp = |a: __m256, b: __m256, t: __m256| _mm256_add_ps(a, _mm256_mul_ps(t, _mm256_sub_ps(b, a)));
    let b0 = _mm256_broadcastd_epi32(_mm256_castsi256_si128(base));
    let steps = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    if _mm256_movemask_epi8(_mm256_cmpeq_epi32(base, _mm256_add_epi32(b0, steps))) == -1 {
        let r0 = p.add(_mm256_cvtsi256_si32(base) as usize);
        let x_lerp = |off: usize| lerp(_mm256_loadu_ps(r0.add(off)), _mm256_loadu_ps(r0.add(off + 1)), t[0]);
        let y0 = lerp(x_lerp(0), x_lerp(sx), t[1]);
        let y1 = lerp(x_lerp(sxy), x_lerp(sxy + sx), t[1]);
        return lerp(y0, y1, t[2]);
    }
    let x_lerp = |off: usize| {
        let (a, b) = pairs8(p, _mm256_add_epi32(base, _mm256_set1_epi32(off as i32)));
        lerp(a, b, t[0])
    };
    let y0 = lerp(x_lerp(0), x_lerp(sx), t[1]);
    let y1 = lerp(x_lerp(sxy), x_lerp(sxy + sx), t[1]);
    lerp(y0, y1, t[2])
}

/// The face centres of one row of a face component, eight at a time: `GridDims::face_pos` in
/// lanes, `(index + ½)·dx` along each axis less `½dx` along the component's own.
struct RowCentres {
    axis: usize,
    dx: f32,
    y: std::arch::x86_64::__m256,
    z: std::arch::x86_64::__m256,
}

impl RowCentres {
    /// Row `(j, k)` of component `axis`.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn new(axis: usize, j: usize, k: usize, dx: f32) -> Self {
        use std::arch::x86_64::_mm256_set1_ps;
        let coord = |idx: usize, b: usize| {
            let c = (idx as f32 + 0.5) * dx;
            if b == axis {
                c - 0.5 * dx
            } else {
                c
            }
        };
        Self {
            axis,
            dx,
            y: _mm256_set1_ps(coord(j, 1)),
            z: _mm256_set1_ps(coord(k, 2)),
        }
    }

    /// The centres of faces `i0 .. i0 + 8`.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn at(&self, i0: usize) -> [std::arch::x86_64::__m256; 3] {
        use std::arch::x86_64::*;
        let splat = _mm256_set1_ps;
        let lanes = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
        let mut xs = _mm256_mul_ps(
            _mm256_add_ps(_mm256_add_ps(splat(i0 as f32), lanes), splat(0.5)),
            splat(self.dx),
        );
        if self.axis == 0 {
            xs = _mm256_sub_ps(xs, splat(0.5 * self.dx));
        }
        [xs, self.y, self.z]
    }
}

/// The RK2 departure points `x − dt·u(x − ½dt·u1)` of eight points `x` through `vel` (`u1` the
/// velocity at `x`): the midpoint `x − (½dt)·u1`, then `x − dt·u2`, as the one-point backtrace.
///
/// # Safety
/// The CPU must support AVX2 and `vel` must report [`VelocitySampler::simd8`].
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn departure8(
    vel: &VelocitySampler,
    x: [std::arch::x86_64::__m256; 3],
    u1: [std::arch::x86_64::__m256; 3],
    dt: f32,
) -> [std::arch::x86_64::__m256; 3] {
    use std::arch::x86_64::*;
    let (half_dt, dtv) = (_mm256_set1_ps(0.5 * dt), _mm256_set1_ps(dt));
    let xm: [__m256; 3] = std::array::from_fn(|b| _mm256_sub_ps(x[b], _mm256_mul_ps(half_dt, u1[b])));
    let u2 = vel.sample8_soa(xm);
    std::array::from_fn(|b| _mm256_sub_ps(x[b], _mm256_mul_ps(dtv, u2[b])))
}

/// [`VelocitySampler::backtrace_row8`] (trilinear or clamped Catmull–Rom) with AVX2, the
/// coordinates in lanes throughout.
///
/// # Safety
/// The CPU must support AVX2 and both samplers must report [`VelocitySampler::simd8`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn backtrace_row8_avx2(
    vel: &VelocitySampler,
    q: &VelocitySampler,
    row: &FaceRow,
    dt: f32,
    interp: Interp,
    out: &mut [f32],
) {
    use std::arch::x86_64::*;
    let FaceRow {
        axis,
        j,
        k,
        u1,
        qa,
        fixed,
    } = *row;
    let centres = RowCentres::new(axis, j, k, vel.dx());
    for i0 in (0..out.len()).step_by(8) {
        let xb = departure8(vel, centres.at(i0), lanes8(&u1[i0..i0 + 8]), dt);
        let vals = match interp {
            Interp::Trilinear => q.component8_soa(axis, xb),
            Interp::CatmullRom => cubic8_soa(q, axis, xb),
        };
        let o = &mut out[i0..i0 + 8];
        _mm256_storeu_ps(o.as_mut_ptr(), vals);
        for (l, &fx) in fixed[i0..i0 + 8].iter().enumerate() {
            if fx != 0 {
                o[l] = qa[i0 + l];
            }
        }
    }
}

/// [`VelocitySampler::departure_stencils_row8`] with AVX2.
///
/// # Safety
/// The CPU must support AVX2, `vel` and `old` must report [`VelocitySampler::simd8`], and `phi`
/// must hold as many faces as component `axis` of `old`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn departure_stencils_row8_avx2(
    vel: &VelocitySampler,
    old: &VelocitySampler,
    phi: &[f32],
    axis: usize,
    j: usize,
    k: usize,
    dt: f32,
    out: &mut [[f32; 4]],
) {
    let centres = RowCentres::new(axis, j, k, vel.dx());
    for i0 in (0..out.len()).step_by(8) {
        let x = centres.at(i0);
        let xb = departure8(vel, x, vel.sample8_soa(x), dt);
        let r = match old.lattice8(xb) {
            Some(lat) => stencil8(old, phi, axis, &lat),
            None => one_by_one8(xb, |p| {
                let dims = &old.vel.dims;
                stencil_bounds_and_sums(&trilinear_stencil(dims, axis, p, old.periodic), &old.vel.c[axis], phi)
            }),
        };
        for l in 0..8 {
            out[i0 + l] = [r[0][l], r[1][l], r[2][l], r[3][l]];
        }
    }
}

/// `[min, max]` of the eight `old` values of component `axis` around eight points (their lattice
/// coordinates `lat`), `Σ w·phi` and `Σ w·old` over the corners in [`trilinear_stencil`]'s order
/// with its weights `(wi·wj)·wk`, as [`stencil_bounds_and_sums`]: `out[c][l]` for point `l`.
///
/// # Safety
/// The CPU must support AVX2, `old` must report [`VelocitySampler::simd8`], `lat` must come from
/// its [`VelocitySampler::lattice8`] and `phi` must hold as many faces as component `axis`.
#[target_feature(enable = "avx2")]
unsafe fn stencil8(old: &VelocitySampler, phi: &[f32], axis: usize, lat: &Lattice8) -> [[f32; 8]; 4] {
    use std::arch::x86_64::*;
    let splat = _mm256_set1_ps;
    let [n0, n1, _] = old.n;
    let sx = n0 + usize::from(axis == 0);
    let sxy = sx * (n1 + usize::from(axis == 1));
    let (face, centre) = lat;
    let pick = |b: usize| if b == axis { face[b] } else { centre[b] };
    let l = [pick(0), pick(1), pick(2)];
    let (f_old, f_phi) = (old.vel.c[axis].as_ptr(), phi.as_ptr());
    let one = splat(1.0);
    // Per axis: the lower and upper node's offset (times the axis's stride) and weight.
    let stride = |v: __m256i, s: usize| _mm256_mullo_epi32(v, _mm256_set1_epi32(s as i32));
    let ends = |b: usize, s: usize| {
        [
            (stride(l[b].lo, s), _mm256_sub_ps(one, l[b].t)),
            (stride(l[b].hi, s), l[b].t),
        ]
    };
    let (ea, eb, ec) = (
        [(l[0].lo, _mm256_sub_ps(one, l[0].t)), (l[0].hi, l[0].t)],
        ends(1, sx),
        ends(2, sxy),
    );
    let mut lo = splat(f32::INFINITY);
    let mut hi = splat(f32::NEG_INFINITY);
    let mut s_phi = _mm256_setzero_ps();
    // An iterator's sum of f32 starts from −0.0, the loop's sum from 0.0.
    let mut s_old = splat(-0.0);
    for q in 0..8 {
        let ((ia, wa), (ib, wb), (ic, wc)) = (ea[q & 1], eb[(q >> 1) & 1], ec[q >> 2]);
        let w = _mm256_mul_ps(_mm256_mul_ps(wa, wb), wc);
        let idx = _mm256_add_epi32(ia, _mm256_add_epi32(ib, ic));
        let v = _mm256_i32gather_ps::<4>(f_old, idx);
        lo = _mm256_min_ps(v, lo);
        hi = _mm256_max_ps(v, hi);
        s_phi = _mm256_add_ps(s_phi, _mm256_mul_ps(w, _mm256_i32gather_ps::<4>(f_phi, idx)));
        s_old = _mm256_add_ps(s_old, _mm256_mul_ps(w, v));
    }
    let mut r = [[0.0f32; 8]; 4];
    for (o, v) in r.iter_mut().zip([lo, hi, s_phi, s_old]) {
        _mm256_storeu_ps(o.as_mut_ptr(), v);
    }
    r
}
