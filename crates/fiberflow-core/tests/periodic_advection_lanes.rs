//! The eight-lane advection paths on periodic axes against the one-face path, bitwise.
//!
//! On a periodic axis a departure point wraps into the box and a stencil that straddles the seam
//! takes nodes from both ends. The AVX2 rows (`VelocitySampler::backtrace_row8`, trilinear and
//! clamped Catmull–Rom) and the eight-point sampler (`sample8`, `component8`) must give the
//! values of the one-point path (`backtrace_from`, `component`, `sample_cubic`, `sample`) bit for
//! bit, for every combination of periodic axes, on odd grid sizes and on an axis of two cells,
//! with random fields, departure points carried across the seam by several cells, points more
//! than a period outside the box, points exactly on the seam, NaN and infinities.
use fiberflow_core::fluid::advect::semi_lagrangian::{advect_field_then, backtrace_from};
use fiberflow_core::grid::interp::Interp;
use fiberflow_core::grid::{
    face_velocity_row, sample_cubic, Boundary, CellFlags, DomainBoundaries, Face, FaceMasks, GridDims, MacVelocity,
    VelocitySampler,
};

/// A reproducible stream of uniform numbers in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn between(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.next()
    }
}

/// A face field set face by face, in order, to `f(component, face centre)`.
fn field(dims: GridDims, mut f: impl FnMut(usize, [f32; 3]) -> f32) -> MacVelocity {
    let mut v = MacVelocity::zeros(dims);
    for a in 0..3 {
        let s = dims.face_shape(a);
        for k in 0..s[2] {
            for j in 0..s[1] {
                for i in 0..s[0] {
                    v.c[a][dims.face(a, i, j, k)] = f(a, dims.face_pos(a, i, j, k));
                }
            }
        }
    }
    v
}

/// The eight combinations of periodic axes.
fn periodic_combinations() -> impl Iterator<Item = [bool; 3]> {
    (0..8).map(|m| [m & 1 != 0, m & 2 != 0, m & 4 != 0])
}

fn boundaries(periodic: [bool; 3]) -> DomainBoundaries {
    let mut bc = DomainBoundaries::closed();
    for f in Face::ALL {
        if periodic[f.axis()] {
            bc.set(f, Boundary::Periodic);
        }
    }
    bc
}

fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Velocity fields that carry departure points `cells` cells on average: random per face, and a
/// uniform drift with random noise (whole rows cross the seam together); and uniform drifts of
/// whole periods (with `dx` and `dt` powers of two the departure points land exactly on the seam
/// and a period or two outside it).
fn velocities(dims: GridDims, dt: f32, rng: &mut Lcg) -> Vec<MacVelocity> {
    let mut out = Vec::new();
    let ext = dims.extent();
    for m in [1.0f32, -1.0, 2.0, -2.0] {
        out.push(field(dims, |c, _| [m, -m, 0.5 * m][c] * ext[c] / dt));
    }
    for cells in [0.0f32, 0.7, 3.5, 9.0] {
        let a = cells * dims.dx / dt;
        out.push(field(dims, |_, _| rng.between(-a, a)));
        let drift = [3.7 * a, -2.3 * a, 4.1 * a];
        out.push(field(dims, |c, _| drift[c] / 3.5 + rng.between(-0.05 * a, 0.05 * a)));
    }
    out
}

/// A random advected field with plateaus of ±0 and a NaN.
fn advected_field(dims: GridDims, rng: &mut Lcg) -> MacVelocity {
    let mut q = field(dims, |_, p| {
        let r = rng.between(-1.0, 1.0);
        if p[2] > 0.5 * dims.extent()[2] && p[0] < 0.3 * dims.extent()[0] {
            if r > 0.0 {
                0.0
            } else {
                -0.0
            }
        } else {
            r
        }
    });
    q.c[1][dims.face(1, dims.n[0] / 2, 1, dims.n[2] - 1)] = f32::NAN;
    q
}

#[test]
fn periodic_rows_of_eight_equal_the_one_face_path_bitwise() {
    let mut rng = Lcg(0x5eed);
    let dt = 0.0625;
    for dims in [
        GridDims::new(19, 9, 7, 0.125),
        GridDims::new(13, 11, 2, 0.07),
        GridDims::new(2, 5, 17, 0.2),
    ] {
        for periodic in periodic_combinations() {
            let masks = FaceMasks::build(&CellFlags::all_fluid(dims), &boundaries(periodic));
            let q = advected_field(dims, &mut rng);
            for v in velocities(dims, dt, &mut rng) {
                let (sv, sq) = (VelocitySampler::new(&v, periodic), VelocitySampler::new(&q, periodic));
                assert_eq!(
                    sv.simd8(),
                    avx2(),
                    "the eight-lane rows must run wherever AVX2 is there"
                );
                for interp in [Interp::Trilinear, Interp::CatmullRom] {
                    let mut out = MacVelocity::zeros(dims);
                    advect_field_then(&v, &q, &mut out, &masks, periodic, dt, interp, None);
                    let mut u1 = Vec::new();
                    for axis in 0..3 {
                        let s = dims.face_shape(axis);
                        for k in 0..s[2] {
                            for j in 0..s[1] {
                                face_velocity_row(&v, axis, j, k, periodic, &mut u1);
                                for (i, &u) in u1.iter().enumerate() {
                                    let f = dims.face(axis, i, j, k);
                                    let want = if masks.fixed[axis][f] != 0 {
                                        q.c[axis][f]
                                    } else {
                                        let xb = backtrace_from(&sv, dims.face_pos(axis, i, j, k), u, dt);
                                        match interp {
                                            Interp::Trilinear => sq.component(axis, xb),
                                            Interp::CatmullRom => sample_cubic(&q.c[axis], &dims, axis, xb, periodic),
                                        }
                                    };
                                    assert_eq!(
                                        out.c[axis][f].to_bits(),
                                        want.to_bits(),
                                        "{interp:?} {periodic:?} {:?}: axis {axis} face ({i}, {j}, {k})",
                                        dims.n
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn periodic_samplers_of_eight_equal_one_point_at_a_time_bitwise() {
    let mut rng = Lcg(0xfeed);
    // dx a power of two: the seam coordinates below are exact lattice coordinates.
    let dims = GridDims::new(11, 7, 5, 0.125);
    let ext = dims.extent();
    let v = field(dims, |_, _| rng.between(-1.0, 1.0));
    // Per axis: on the seam, a hair either side of it, a period either side, beyond a period
    // (the exact-remainder fallback), and non-finite values.
    let special = |b: usize, r: &mut Lcg| -> f32 {
        let (l, h) = (ext[b], 0.5 * dims.dx);
        let c = [
            0.0,
            -0.0,
            l,
            -l,
            2.0 * l,
            -1e-7,
            l - 1e-6,
            l + h,
            -h,
            -l - 1e-6,
            2.0 * l - 1e-6,
            3.3 * l,
            -2.2 * l,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        c[(r.next() * c.len() as f32) as usize % c.len()]
    };
    for periodic in periodic_combinations() {
        let s = VelocitySampler::new(&v, periodic);
        for round in 0..400 {
            let pts: [[f32; 3]; 8] = match round % 4 {
                // Anywhere within a period of the box.
                0 => std::array::from_fn(|_| std::array::from_fn(|b| rng.between(-ext[b], 2.0 * ext[b]))),
                // A row of points one cell apart along x, crossing the seam.
                1 => {
                    let (x0, y, z) = (
                        rng.between(-0.6, 0.1) * ext[0],
                        rng.next() * ext[1],
                        rng.next() * ext[2],
                    );
                    std::array::from_fn(|l| [x0 + dims.dx * l as f32, y, z])
                }
                // One special coordinate per point.
                2 => std::array::from_fn(|_| {
                    let mut p: [f32; 3] = std::array::from_fn(|b| rng.next() * ext[b]);
                    let b = (rng.next() * 3.0) as usize % 3;
                    p[b] = special(b, &mut rng);
                    p
                }),
                _ => std::array::from_fn(|_| std::array::from_fn(|b| special(b, &mut rng))),
            };
            let batch = s.sample8(&pts);
            for (l, p) in pts.iter().enumerate() {
                let one = s.sample(*p);
                assert_eq!(batch[l].map(f32::to_bits), one.map(f32::to_bits), "{periodic:?} {p:?}");
            }
            for axis in 0..3 {
                let comp = s.component8(axis, &pts);
                for (l, p) in pts.iter().enumerate() {
                    let one = s.component(axis, *p);
                    assert_eq!(comp[l].to_bits(), one.to_bits(), "{periodic:?} axis {axis} {p:?}");
                }
            }
        }
    }
}
