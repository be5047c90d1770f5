//! The eight-lane AVX2 path of the clamped Catmull–Rom sampler ([`super::catmull_rom`]): eight
//! points in lanes, the per-axis indices and weights once per point, and the 64 taps of each
//! point as 16 rows of four x-neighbours. Every lane performs the scalar path's operations in
//! its order (no fused multiply–adds; the selects of the clamp as `maxps`/`minps` with the same
//! operand order), so every result equals [`super::catmull_rom::sample_cubic`] bitwise; only
//! the loads differ with the layout of the eight stencils:
//! - all eight x-rows consecutive on shared y and z nodes (a smooth flow carries neighbouring
//!   faces to neighbouring points): each of the 16 rows is four unaligned 8-wide loads;
//! - x-stencils inside the lattice but not consecutive: per row, eight 4-wide loads transposed
//!   into the four tap vectors;
//! - an x-stencil clamped at a wall (nodes repeated) or wrapped across a periodic seam: gathers.
//!
//! On a periodic axis each lane's coordinate wraps as the scalar path's `rem_euclid` does and
//! its four nodes are taken modulo the cell count; a lane more than a period outside the box
//! sends its batch of eight down the scalar path.
#![cfg(target_arch = "x86_64")]

use super::catmull_rom::sample_cubic;
use super::periodic_avx2::{all8 as all, one_by_one8, one_period8};
use super::VelocitySampler;
use std::arch::x86_64::*;

/// How the taps of eight stencils are loaded.
#[derive(Clone, Copy, PartialEq)]
enum Layout {
    Consecutive,
    Inside,
    Gather,
}

/// The four node indices (clamped to `[0, n_nodes − 1]`), the lower node and the Catmull–Rom
/// weights of eight lattice coordinates `g` along an axis of `n_nodes ≥ 2` nodes.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
unsafe fn axis8(g: __m256, n_nodes: usize) -> ([__m256i; 4], __m256i, [__m256; 4]) {
    // g > 0 ? g : 0 (NaN lands on 0), then g < max ? g : max, as the scalar selects.
    let g = _mm256_max_ps(g, _mm256_setzero_ps());
    let g = _mm256_min_ps(g, _mm256_set1_ps((n_nodes - 1) as f32));
    let i0 = _mm256_min_epi32(_mm256_cvttps_epi32(g), _mm256_set1_epi32(n_nodes as i32 - 2));
    let t = _mm256_sub_ps(g, _mm256_cvtepi32_ps(i0));
    let one = _mm256_set1_epi32(1);
    let idx = [
        _mm256_max_epi32(_mm256_sub_epi32(i0, one), _mm256_setzero_si256()),
        i0,
        _mm256_add_epi32(i0, one),
        _mm256_min_epi32(
            _mm256_add_epi32(i0, _mm256_set1_epi32(2)),
            _mm256_set1_epi32(n_nodes as i32 - 1),
        ),
    ];
    (idx, i0, weights8(t))
}

/// The four node indices (modulo `n`), the lower node and the Catmull–Rom weights of eight
/// lattice coordinates `g` along a periodic axis of `n ≥ 2` cells: `g` wrapped into `[0, n)` as
/// `rem_euclid` wraps it (`g + n` below the box, exactly −0 at `g = −n`; `g − n`, exact, above).
/// `None` if a lane lies more than a period outside.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
unsafe fn axis8_periodic(g: __m256, n: usize) -> Option<([__m256i; 4], __m256i, [__m256; 4])> {
    let nv = _mm256_set1_ps(n as f32);
    let (g, inside, below) = one_period8(g, n as f32)?;
    let up = _mm256_blendv_ps(
        _mm256_add_ps(g, nv),
        _mm256_set1_ps(-0.0),
        _mm256_cmp_ps::<_CMP_EQ_OQ>(g, _mm256_set1_ps(-(n as f32))),
    );
    let g = _mm256_blendv_ps(_mm256_blendv_ps(_mm256_sub_ps(g, nv), up, below), g, inside);
    let ni = _mm256_set1_epi32(n as i32);
    let i0 = _mm256_min_epi32(_mm256_cvttps_epi32(g), _mm256_sub_epi32(ni, _mm256_set1_epi32(1)));
    let t = _mm256_sub_ps(g, _mm256_cvtepi32_ps(i0));
    // i mod n for i ∈ [−1, n + 1] (n ≥ 2): add n below 0, subtract it from n up.
    let wrap = |i: __m256i| {
        let i = _mm256_add_epi32(i, _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), i), ni));
        _mm256_sub_epi32(i, _mm256_andnot_si256(_mm256_cmpgt_epi32(ni, i), ni))
    };
    let idx = [-1, 0, 1, 2].map(|q| wrap(_mm256_add_epi32(i0, _mm256_set1_epi32(q))));
    Some((idx, i0, weights8(t)))
}

/// [`super::catmull_rom::weights`] in lanes, the same operations in the same order.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
unsafe fn weights8(t: __m256) -> [__m256; 4] {
    let (add, sub, mul, c) = (_mm256_add_ps, _mm256_sub_ps, _mm256_mul_ps, _mm256_set1_ps);
    let t2 = mul(t, t);
    let t3 = mul(t2, t);
    let neg_t3 = _mm256_xor_ps(t3, c(-0.0));
    [
        mul(c(0.5), sub(add(neg_t3, mul(c(2.0), t2)), t)),
        mul(c(0.5), add(sub(mul(c(3.0), t3), mul(c(5.0), t2)), c(2.0))),
        mul(c(0.5), add(add(mul(c(-3.0), t3), mul(c(4.0), t2)), t)),
        mul(c(0.5), sub(t3, t2)),
    ]
}

/// Lane 0 of `v` in every lane.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
unsafe fn lane0(v: __m256i) -> __m256i {
    _mm256_broadcastd_epi32(_mm256_castsi256_si128(v))
}

/// The tensor-product sum of the 16 rows of four x-taps that `taps(b, c)` loads (row `b` along
/// y, `c` along z), x first, then y, then z, each from 0 as in the scalar path, and the minimum
/// and maximum of the eight inner taps: `(sum, lo, hi)`. Generic over the loads so that each
/// layout gets its own unrolled copy.
///
/// # Safety
/// The CPU must support AVX2 and `taps` must be safe to call for every row.
#[target_feature(enable = "avx2")]
unsafe fn combine<F: Fn(usize, usize) -> [__m256; 4]>(w: &[[__m256; 4]; 3], taps: F) -> (__m256, __m256, __m256) {
    let (add, mul) = (_mm256_add_ps, _mm256_mul_ps);
    let mut lo = _mm256_set1_ps(f32::INFINITY);
    let mut hi = _mm256_set1_ps(f32::NEG_INFINITY);
    let mut sum = _mm256_setzero_ps();
    for c in 0..4 {
        let mut plane = _mm256_setzero_ps();
        for b in 0..4 {
            let r = taps(b, c);
            let mut line = _mm256_setzero_ps();
            for a in 0..4 {
                line = add(line, mul(w[0][a], r[a]));
            }
            if (1..3).contains(&b) && (1..3).contains(&c) {
                for &v in &r[1..3] {
                    lo = _mm256_min_ps(v, lo);
                    hi = _mm256_max_ps(v, hi);
                }
            }
            plane = add(plane, mul(w[1][b], line));
        }
        sum = add(sum, mul(w[2][c], plane));
    }
    (sum, lo, hi)
}

/// The clamped Catmull–Rom value of component `axis` of `q`'s field at eight points (their
/// coordinates in lanes).
///
/// # Safety
/// The CPU must support AVX2 and `q` must report [`VelocitySampler::simd8`] (≥ 2 cells per axis,
/// component lengths checked, indices within i32): the clamps and wraps then keep every loaded
/// index inside the component.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn cubic8_soa(q: &VelocitySampler, axis: usize, x: [__m256; 3]) -> __m256 {
    let d = &q.vel.dims;
    let s = d.face_shape(axis);
    let f = &q.vel.c[axis];
    let p = f.as_ptr();
    let inv = _mm256_set1_ps(q.inv_dx);
    let mut idx = [[_mm256_setzero_si256(); 4]; 3];
    let mut i0 = [_mm256_setzero_si256(); 3];
    let mut w = [[_mm256_setzero_ps(); 4]; 3];
    for b in 0..3 {
        let g = _mm256_mul_ps(x[b], inv);
        let g = if b == axis {
            g
        } else {
            _mm256_sub_ps(g, _mm256_set1_ps(0.5))
        };
        (idx[b], i0[b], w[b]) = if q.periodic[b] {
            match axis8_periodic(g, d.n[b]) {
                Some(a) => a,
                None => {
                    let v = one_by_one8(x, |p| [sample_cubic(f, d, axis, p, q.periodic)]);
                    return _mm256_loadu_ps(v[0].as_ptr());
                }
            }
        } else {
            axis8(g, s[b])
        };
    }
    let (sx, sxy) = (s[0] as i32, (s[0] * s[1]) as i32);
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    // Inside: every x-stencil is i0 − 1 ..= i0 + 2, neither clamped at a wall nor wrapped.
    let one = _mm256_set1_epi32(1);
    let inside = all(_mm256_and_si256(
        _mm256_cmpeq_epi32(idx[0][0], _mm256_sub_epi32(i0[0], one)),
        _mm256_cmpeq_epi32(idx[0][3], _mm256_add_epi32(i0[0], _mm256_set1_epi32(2))),
    ));
    let layout = if !inside {
        Layout::Gather
    } else if all(_mm256_cmpeq_epi32(i0[0], _mm256_add_epi32(lane0(i0[0]), lanes)))
        && all(_mm256_cmpeq_epi32(i0[1], lane0(i0[1])))
        && all(_mm256_cmpeq_epi32(i0[2], lane0(i0[2])))
    {
        Layout::Consecutive
    } else {
        Layout::Inside
    };
    let start = _mm256_sub_epi32(i0[0], _mm256_set1_epi32(1));
    // The start of row (b, c) of every lane (its x-stencil's first node in `Inside` layouts).
    let row_off = |b: usize, c: usize| {
        _mm256_add_epi32(
            _mm256_mullo_epi32(idx[1][b], _mm256_set1_epi32(sx)),
            _mm256_mullo_epi32(idx[2][c], _mm256_set1_epi32(sxy)),
        )
    };
    let (sum, lo, hi) = match layout {
        Layout::Consecutive => combine(&w, |b, c| {
            let r = p.add(_mm256_cvtsi256_si32(_mm256_add_epi32(row_off(b, c), start)) as usize);
            std::array::from_fn(|a| _mm256_loadu_ps(r.add(a)))
        }),
        Layout::Inside => combine(&w, |b, c| {
            let mut o = [0i32; 8];
            _mm256_storeu_si256(o.as_mut_ptr() as *mut __m256i, _mm256_add_epi32(row_off(b, c), start));
            let row = |l: usize| {
                _mm256_set_m128(
                    _mm_loadu_ps(p.add(o[l + 4] as usize)),
                    _mm_loadu_ps(p.add(o[l] as usize)),
                )
            };
            let (v0, v1, v2, v3) = (row(0), row(1), row(2), row(3));
            let (t0, t1) = (_mm256_unpacklo_ps(v0, v1), _mm256_unpackhi_ps(v0, v1));
            let (t2, t3) = (_mm256_unpacklo_ps(v2, v3), _mm256_unpackhi_ps(v2, v3));
            [
                _mm256_shuffle_ps::<0x44>(t0, t2),
                _mm256_shuffle_ps::<0xEE>(t0, t2),
                _mm256_shuffle_ps::<0x44>(t1, t3),
                _mm256_shuffle_ps::<0xEE>(t1, t3),
            ]
        }),
        Layout::Gather => combine(&w, |b, c| {
            let off = row_off(b, c);
            std::array::from_fn(|a| _mm256_i32gather_ps::<4>(p, _mm256_add_epi32(off, idx[0][a])))
        }),
    };
    // sum NaN ? sum : min(hi, max(lo, sum)), the scalar selects' operand order.
    let clamped = _mm256_min_ps(hi, _mm256_max_ps(lo, sum));
    _mm256_blendv_ps(clamped, sum, _mm256_cmp_ps::<_CMP_UNORD_Q>(sum, sum))
}
