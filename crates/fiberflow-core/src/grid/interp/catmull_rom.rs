//! Clamped Catmull–Rom interpolation of MAC face fields.
//!
//! The tensor-product Catmull–Rom cubic (Fedkiw, Stam & Jensen 2001, §3.3) of face component
//! `axis` at a world position, on the component's own lattice (the coordinates of
//! [`super::sample_face`]): 4 × 4 × 4 lattice values, combined along x first (16 row sums), then
//! y, then z. It reproduces quadratics exactly, so its interpolation error is O(dx³) per sample
//! against the trilinear O(dx²). The cubic overshoots next to steep gradients; as in Selle et al.
//! (2008, §4) the value is clamped to the range of the eight lattice values around the point, so
//! no new extrema appear. Off a periodic axis the stencil is clamped to the lattice (the end
//! nodes repeat); on a periodic axis it wraps.
//!
//! The minima, maxima and the clamp are written as comparisons and selects, so every operation
//! and its order are defined exactly: the eight-lane AVX2 path of
//! [`super::VelocitySampler::backtrace_row8`] with [`super::Interp::CatmullRom`] performs the
//! same ones and gives the same values, bitwise.

use crate::grid::GridDims;

/// The Catmull–Rom weights of the four nodes around fraction `t ∈ [0, 1]`.
#[inline(always)]
pub(super) fn weights(t: f32) -> [f32; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// The four lattice indices and Catmull–Rom weights along one axis at lattice coordinate `g`.
#[inline]
fn axis_cubic(g: f32, n_nodes: usize, n_cells: usize, periodic: bool) -> ([usize; 4], [f32; 4]) {
    let (base, t) = if periodic {
        let n = n_cells as f32;
        let g = if g.is_finite() { g.rem_euclid(n) } else { 0.0 };
        let i0 = (g.floor() as usize).min(n_cells - 1);
        (i0 as isize, g - i0 as f32)
    } else if n_nodes == 1 {
        (0, 0.0)
    } else {
        // Clamp to [0, n_nodes − 1] (NaN fails the first comparison and lands on 0); the
        // truncation is the floor there.
        let g = if g > 0.0 { g } else { 0.0 };
        let max = (n_nodes - 1) as f32;
        let g = if g < max { g } else { max };
        let i0 = (g as usize).min(n_nodes - 2);
        (i0 as isize, g - i0 as f32)
    };
    let idx = std::array::from_fn(|q| {
        let i = base + q as isize - 1;
        if periodic {
            i.rem_euclid(n_cells as isize) as usize
        } else {
            i.clamp(0, n_nodes as isize - 1) as usize
        }
    });
    (idx, weights(t))
}

/// The clamp of the cubic's value `sum` to `[lo, hi]`, the range of the eight inner nodes. A NaN
/// anywhere in the stencil makes `sum` NaN, and NaN is returned as it is so that the blow-up
/// check sees it.
#[inline(always)]
pub(super) fn clamp_to_range(sum: f32, lo: f32, hi: f32) -> f32 {
    if sum.is_nan() {
        return sum;
    }
    let m = if lo > sum { lo } else { sum };
    if hi < m {
        hi
    } else {
        m
    }
}

/// Clamped Catmull–Rom value of face component `axis` of `field` at world position `pos` (m).
pub fn sample_cubic(field: &[f32], dims: &GridDims, axis: usize, pos: [f32; 3], periodic: [bool; 3]) -> f32 {
    let s = dims.face_shape(axis);
    assert_eq!(
        field.len(),
        s[0] * s[1] * s[2],
        "sample_cubic: field length does not match the grid"
    );
    let inv = 1.0 / dims.dx;
    let ax: [([usize; 4], [f32; 4]); 3] = std::array::from_fn(|b| {
        let g = if b == axis { pos[b] * inv } else { pos[b] * inv - 0.5 };
        axis_cubic(g, s[b], dims.n[b], periodic[b])
    });
    let (sx, sxy) = (s[0], s[0] * s[1]);
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    let mut sum = 0.0f32;
    for (c, &k) in ax[2].0.iter().enumerate() {
        let mut plane = 0.0f32;
        for (b, &j) in ax[1].0.iter().enumerate() {
            let row = &field[sx * j + sxy * k..];
            let mut line = 0.0f32;
            for a in 0..4 {
                line += ax[0].1[a] * row[ax[0].0[a]];
            }
            if (1..3).contains(&b) && (1..3).contains(&c) {
                for a in 1..3 {
                    let v = row[ax[0].0[a]];
                    lo = if v < lo { v } else { lo };
                    hi = if v > hi { v } else { hi };
                }
            }
            plane += ax[1].1[b] * line;
        }
        sum += ax[2].1[c] * plane;
    }
    clamp_to_range(sum, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::MacVelocity;

    /// Catmull–Rom reproduces quadratics exactly (not cubics): a quadratic along each axis must be
    /// interpolated to round-off away from the clamped ends.
    #[test]
    fn quadratic_fields_are_interpolated_exactly_inside_the_lattice() {
        let dims = GridDims::new(12, 10, 8, 0.1);
        let mut vel = MacVelocity::zeros(dims);
        let f = |x: [f32; 3]| 1.0 + 2.0 * x[0] - 3.0 * x[1] * x[1] + x[0] * x[2] + 0.5 * x[2] * x[2];
        vel.fill_with(|_, x| f(x));
        for axis in 0..3 {
            for p in [[0.43f32, 0.37, 0.29], [0.61, 0.52, 0.41], [0.35, 0.45, 0.33]] {
                let got = sample_cubic(&vel.c[axis], &dims, axis, p, [false; 3]);
                // The clamp binds only where the cubic leaves the eight-value range: not for this
                // smooth field at these points.
                assert!((got - f(p)).abs() < 2e-5, "axis {axis} at {p:?}: {got} vs {}", f(p));
            }
        }
    }

    #[test]
    fn the_clamped_cubic_never_leaves_the_range_of_its_eight_neighbours() {
        let dims = GridDims::new(16, 4, 4, 1.0);
        let mut vel = MacVelocity::zeros(dims);
        // A step: the unclamped cubic overshoots next to it.
        vel.fill_with(|_, x| if x[0] < 8.0 { 0.0 } else { 1.0 });
        for i in 0..100 {
            let x = 6.0 + 0.04 * i as f32;
            let v = sample_cubic(&vel.c[0], &dims, 0, [x, 2.0, 2.0], [false; 3]);
            assert!((0.0..=1.0).contains(&v), "{v} at x = {x}");
        }
    }

    #[test]
    fn a_nan_in_the_stencil_survives_the_clamp() {
        let dims = GridDims::new(8, 8, 8, 1.0);
        let mut vel = MacVelocity::zeros(dims);
        let f = dims.face(1, 4, 4, 4);
        vel.c[1][f] = f32::NAN;
        assert!(sample_cubic(&vel.c[1], &dims, 1, [4.2, 4.1, 4.3], [false; 3]).is_nan());
        assert_eq!(sample_cubic(&vel.c[1], &dims, 1, [1.2, 1.1, 1.3], [false; 3]), 0.0);
    }
}
