//! Coulomb friction on a slope: a stiff straight fiber lying on the floor wall under gravity tilted
//! by θ (the floor is the slope), fluid coupling off, μ = 0.5. With tan θ < μ it stays put (moves
//! less than 1% of its length in 1 s); with tan θ > μ it slides with the acceleration
//! `g (sin θ − μ cos θ)` within 3%.
mod common;

use common::contact::contact_params;
use fiberflow_core::fibers::contact::{resolve, ContactParams, ContactWorkspace};
use fiberflow_core::fibers::forces::FiberEnvironment;
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberSet, FiberWorkspace};

const FLOOR: FiberEnvironment<'static> = FiberEnvironment {
    extent: [10.0, 1.0, 1.0],
    periodic: [true, false, true],
    obstacles: &[],
    fluid_density: 0.0,
};

/// Distance (m) the fiber's centre of mass slid along x in `t` seconds on a slope of angle θ.
fn slide(theta: f32, mu: f32, t: f32) -> (f32, f32) {
    let mat = FiberMaterial {
        bending_stiffness: 1e-4,
        friction: Some(mu),
        ..Default::default()
    };
    let r = mat.radius;
    let length = 0.1;
    let mut fibers = FiberSet::new();
    fibers
        .add_straight([1.0, r, 0.45], [0.0, 0.0, 1.0], length, 11, mat)
        .unwrap();
    let g = 9.81f32;
    let params = contact_params(
        [g * theta.sin(), -g * theta.cos(), 0.0],
        ContactParams {
            friction: mu,
            ..Default::default()
        },
    );
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let dt = 1e-3;
    let x0 = fibers.pos.iter().map(|p| p[0]).sum::<f32>() / 11.0;
    for s in 0..(t / dt).round() as usize {
        step_uncoupled(&mut fibers, &mut ws, &params, &FLOOR, s as f64 * dt as f64, dt).unwrap();
        resolve(&mut fibers, &ws, &params, &FLOOR, dt, &mut cws);
    }
    let x1 = fibers.pos.iter().map(|p| p[0]).sum::<f32>() / 11.0;
    let lift = fibers.pos.iter().map(|p| (p[1] - r).abs()).fold(0.0, f32::max);
    (x1 - x0, lift)
}

#[test]
fn fiber_on_a_slope_below_the_friction_angle_stays_put() {
    let (moved, lift) = slide(0.4f32.atan(), 0.5, 1.0);
    assert!(moved.abs() < 0.01 * 0.1, "slid {moved:.3e} m");
    assert!(lift < 0.05 * 2.5e-4, "left the floor by {lift:.3e} m");
}

#[test]
fn fiber_on_a_slope_above_the_friction_angle_slides_at_the_coulomb_acceleration() {
    let (theta, mu, t) = (0.7f32.atan(), 0.5f32, 1.0f32);
    let (moved, _) = slide(theta, mu, t);
    let a = 2.0 * moved / (t * t);
    let want = 9.81 * (theta.sin() - mu * theta.cos());
    assert!((a / want - 1.0).abs() < 0.03, "a = {a:.4} m/s², Coulomb {want:.4} m/s²");
}
