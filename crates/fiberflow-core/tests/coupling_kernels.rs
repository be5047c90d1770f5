//! Operator tests of the coupling kernels (trilinear and Peskin 4-point):
//! - spreading is the exact adjoint of interpolation: `⟨S f, g⟩ = f·(I g)` for random face
//!   fields g, periodic and walled axes, points in the interior and next to walls;
//! - the weights of every stencil sum to 1 (a spread point force keeps its total);
//! - both kernels interpolate linear fields exactly away from walls.

use fiberflow_core::coupling::{for_each_weight, interpolate, spread, Kernel};
use fiberflow_core::grid::{GridDims, MacVelocity};

const POINTS: [[f32; 3]; 4] = [
    [0.93, 0.11, 0.57],
    [0.02, 0.55, 0.31],
    [0.61, 0.79, 0.01],
    [0.45, 0.44, 0.46],
];

#[test]
fn spreading_is_the_adjoint_of_interpolation_for_both_kernels() {
    let d = GridDims::new(7, 8, 6, 0.125);
    for kernel in [Kernel::Trilinear, Kernel::Peskin4] {
        for periodic in [[false; 3], [true, false, true], [true; 3]] {
            for axis in 0..3 {
                let g: Vec<f32> = (0..d.faces(axis))
                    .map(|i| ((i * 7919) % 101) as f32 * 0.01 - 0.5)
                    .collect();
                let mut gv = MacVelocity::zeros(d);
                gv.c[axis] = g.clone();
                for p in POINTS {
                    let mut s = vec![0.0f32; d.faces(axis)];
                    let fixed = vec![0u8; d.faces(axis)];
                    let (free, walls) = spread(&mut s, &fixed, kernel, &d, axis, p, periodic, 2.5);
                    let lhs: f64 = s.iter().zip(&g).map(|(a, b)| *a as f64 * *b as f64).sum();
                    let rhs = 2.5 * interpolate(&gv, kernel, p, periodic).0[axis] as f64;
                    assert!(
                        (lhs - rhs).abs() < 1e-5,
                        "{kernel:?} axis {axis} {periodic:?} at {p:?}: {lhs} vs {rhs}"
                    );
                    let total: f64 = s.iter().map(|&x| x as f64).sum();
                    assert!((total - 2.5).abs() < 1e-5, "{kernel:?}: spread total {total}");
                    assert!((free + walls - 2.5).abs() < 1e-5);
                    let mut wsum = 0.0f32;
                    for_each_weight(kernel, &d, axis, p, periodic, |_, w| {
                        assert!(w >= 0.0);
                        wsum += w;
                    });
                    assert!((wsum - 1.0).abs() < 1e-5, "{kernel:?}: weights sum to {wsum}");
                }
            }
        }
    }
}

#[test]
fn both_kernels_interpolate_linear_fields_exactly_in_the_interior() {
    let d = GridDims::new(12, 12, 12, 0.1);
    let lin = |a: usize, p: [f32; 3]| 0.3 + (a as f32 + 1.0) * p[0] - 0.7 * p[1] + 0.2 * p[2];
    let mut v = MacVelocity::zeros(d);
    v.fill_with(lin);
    for kernel in [Kernel::Trilinear, Kernel::Peskin4] {
        for p in [[0.43f32, 0.57, 0.61], [0.35, 0.81, 0.44], [0.6, 0.6, 0.6]] {
            let (u, _) = interpolate(&v, kernel, p, [false; 3]);
            for a in 0..3 {
                assert!(
                    (u[a] - lin(a, p)).abs() < 1e-5,
                    "{kernel:?} axis {a} at {p:?}: {} vs {}",
                    u[a],
                    lin(a, p)
                );
            }
        }
    }
}
