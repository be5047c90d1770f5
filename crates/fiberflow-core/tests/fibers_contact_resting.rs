//! Resting contact: a fiber pinned at both ends lies across another, also pinned at both ends,
//! under gravity (no fluid), with a contact margin of 10% of the radius. Once it has settled, the
//! overlap left by the contact stage stays below 5% of the radius and every particle is still
//! (speeds below 1e-4 m/s at every step: no jitter). Checked for the implicit response on the
//! default fibers and on fibers 10⁴× stiffer in bending, with one implicit pass (then the
//! projection of the remainder). Measured limits: without the margin, a resting contact flickers
//! between touching and not and speeds of ~4e-4 m/s remain; with the default four passes,
//! ~1.8e-4 m/s.
mod common;

use common::contact::{centreline_distance, contact_params, DOWN, OPEN};
use fiberflow_core::fibers::contact::{resolve, ContactParams, ContactWorkspace};
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberSet, FiberWorkspace};

/// Largest overlap (from the stage and from the geometry) and largest particle speed over the
/// settled part of the run (after 1.5 s of 2 s).
fn settle(bending_stiffness: f32) -> (f32, f32, f32) {
    // Stretch damping stands in for the fluid's: it damps the sag oscillation of the pinned fibers.
    let mat = FiberMaterial {
        bending_stiffness,
        stretch_damping: 0.5,
        ..Default::default()
    };
    let r = mat.radius;
    let mut fibers = FiberSet::new();
    // The lower fiber along z, 2 cm; the upper along x, 6 cm, within the contact margin of it
    // (it sags more and rests on the lower one); both pinned at both ends.
    let n = 25;
    fibers
        .add_straight([0.5, 0.5, 0.49], [0.0, 0.0, 1.0], 0.02, 9, mat.clone())
        .unwrap();
    fibers
        .add_straight([0.4712, 0.5 + 2.05 * r, 0.5], [1.0, 0.0, 0.0], 0.06, n, mat)
        .unwrap();
    for (f, last) in [(0, 8), (1, n - 1)] {
        fibers.pin(f, 0).unwrap();
        fibers.pin(f, last).unwrap();
    }
    let params = contact_params(
        DOWN,
        ContactParams {
            thickness: 0.1 * r,
            passes: 1,
            ..Default::default()
        },
    );
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let dt = 1e-3;
    let (mut pen, mut geo, mut speed) = (0.0f32, 0.0f32, 0.0f32);
    let mut touched = false;
    for s in 0..2000 {
        step_uncoupled(&mut fibers, &mut ws, &params, &OPEN, s as f64 * dt as f64, dt).unwrap();
        let st = resolve(&mut fibers, &ws, &params, &OPEN, dt, &mut cws);
        touched |= st.contacts > 0;
        if s >= 1500 {
            pen = pen.max(st.max_penetration);
            geo = geo.max(2.0 * r - centreline_distance(&fibers, 0, 1));
            let v = fibers.vel.iter().map(|v| v.iter().map(|x| x * x).sum::<f32>().sqrt());
            speed = speed.max(v.fold(0.0, f32::max));
        }
    }
    assert!(touched, "the fibers never touched");
    (pen / r, geo / r, speed)
}

#[test]
fn fiber_resting_across_another_settles_without_penetration_or_jitter() {
    for bending in [1e-6, 1e-2] {
        let (pen, geo, speed) = settle(bending);
        assert!(pen < 0.05, "bending {bending}: the stage left {:.1}% of r", 100.0 * pen);
        assert!(
            geo < 0.05,
            "bending {bending}: the centrelines overlap by {:.1}% of r",
            100.0 * geo
        );
        assert!(
            speed < 1e-4,
            "bending {bending}: a particle still moves at {speed:.2e} m/s"
        );
    }
}
