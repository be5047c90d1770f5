//! Semi-Lagrangian advection with clamped Catmull–Rom interpolation.
//!
//! The characteristics are traced as in [`super::semi_lagrangian`] (RK2 midpoint, trilinear
//! velocity), but the advected field is sampled at the departure point with the tensor-product
//! Catmull–Rom cubic (Fedkiw, Stam & Jensen 2001, §3.3; [`crate::grid::sample_cubic`]) on the
//! component's own lattice: the interpolation error per step falls from O(dx²) to O(dx⁴), so the
//! scheme's numerical diffusion drops from O(dx²/dt) to O(dx⁴/dt). The value is
//! clamped to the range of the eight lattice values around the point (Selle et al. 2008, §4), so
//! no new extrema appear and the scheme stays unconditionally stable. At walls the stencil is
//! clamped to the lattice (the end nodes repeat); on periodic axes it wraps. Rows of faces go
//! eight at a time through the AVX2 backtrace and sampler where the CPU and the grid allow
//! ([`crate::grid::VelocitySampler::backtrace_row8`], bitwise the one-face values). The rows are
//! those of [`super::semi_lagrangian::advect_field_then`] with
//! [`crate::grid::interp::Interp::CatmullRom`].

#[cfg(test)]
mod tests {
    use crate::fluid::advect::semi_lagrangian::tests::assert_rows_equal_the_one_face_path;
    use crate::grid::interp::Interp;
    use crate::grid::{GridDims, MacVelocity};

    /// The eight-lane rows against the one-face path, face by face and bitwise, on a swirl strong
    /// enough to carry departure points across cells, onto the clamped walls and into every load
    /// layout (consecutive, scattered, at a wall), with signed zeros and a NaN in the field.
    #[test]
    fn eight_faces_at_once_equal_the_one_face_cubic_bitwise() {
        let dims = GridDims::new(19, 13, 11, 0.05);
        for (strength, dt) in [(2.0f32, 0.04f32), (0.0, 0.04), (0.3, 0.01), (6.0, 0.05)] {
            let mut v = MacVelocity::zeros(dims);
            v.fill_with(|a, p| strength * (7.0 * p[(a + 1) % 3] + a as f32).sin() * (3.0 * p[(a + 2) % 3]).cos());
            let mut q = MacVelocity::zeros(dims);
            q.fill_with(|a, p| {
                let r = (11.0 * p[0]).sin() * p[1] - p[2] * p[2] + a as f32;
                // Plateaus of ±0 where the clamp's range is a single signed zero.
                if p[2] > 0.4 {
                    if p[0] > 0.5 {
                        -0.0
                    } else {
                        0.0
                    }
                } else {
                    r
                }
            });
            q.c[1][dims.face(1, 9, 6, 2)] = f32::NAN;
            assert_rows_equal_the_one_face_path(&v, &q, dt, Interp::CatmullRom);
        }
    }
}
