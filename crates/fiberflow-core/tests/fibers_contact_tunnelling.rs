//! No tunnelling: a short fiber flies at a fixed one, crossing it, moving 6 radii per step. The
//! contact substeps (the step's motion replayed in pieces of half a radius) stop it: at every step
//! its centreline stays at least 0.95·(r₁ + r₂) from the fixed fiber and it ends on its side. With
//! a single contact substep the same fiber tunnels through (so the check can fail).
mod common;

use common::contact::{contact_params, OPEN};
use fiberflow_core::fibers::contact::{capsule, resolve, ContactParams, ContactWorkspace};
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberSet, FiberWorkspace};

/// Smallest centreline distance between fibers 0 and 1 over the run, and the flying fiber's final
/// centre-of-mass x (the fixed fiber lies at x = 0.5, the flier starts at x < 0.5).
fn fire(max_substeps: u32) -> (f32, f32, usize) {
    let mat = FiberMaterial::default();
    let r = mat.radius;
    let mut fibers = FiberSet::new();
    let fixed = fibers
        .add_straight([0.5, 0.45, 0.5], [0.0, 1.0, 0.0], 0.1, 21, mat.clone())
        .unwrap();
    for p in 0..21 {
        fibers.pin(fixed, p).unwrap();
    }
    // The flier along z, 5 mm from the fixed fiber, at 6 r per 1 ms step.
    let flier = fibers
        .add_straight([0.495, 0.5, 0.48], [0.0, 0.0, 1.0], 0.04, 9, mat)
        .unwrap();
    let dt = 1e-3f32;
    fibers.set_fiber_velocity(flier, [6.0 * r / dt, 0.0, 0.0]);
    let params = contact_params(
        [0.0; 3],
        ContactParams {
            max_substeps,
            ..Default::default()
        },
    );
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let (mut min_d, mut substeps) = (f32::INFINITY, 0);
    for s in 0..20 {
        step_uncoupled(&mut fibers, &mut ws, &params, &OPEN, s as f64 * dt as f64, dt).unwrap();
        substeps = substeps.max(resolve(&mut fibers, &ws, &params, &OPEN, dt, &mut cws).substeps);
        let (a, b) = (fibers.fiber_range(fixed), fibers.fiber_range(flier));
        for i in a.start..a.end - 1 {
            for j in b.start..b.end - 1 {
                let x = &fibers.pos;
                let (s, t) = capsule::closest_parameters(x[i], x[i + 1], x[j], x[j + 1]);
                let (p, q) = (capsule::lerp(x[i], x[i + 1], s), capsule::lerp(x[j], x[j + 1], t));
                min_d = min_d.min((0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>().sqrt());
            }
        }
    }
    let b = fibers.fiber_range(flier);
    let cx = fibers.pos[b.clone()].iter().map(|p| p[0]).sum::<f32>() / b.len() as f32;
    (min_d / (2.0 * r), cx, substeps)
}

#[test]
fn fast_fiber_is_stopped_by_contact_substeps_instead_of_tunnelling() {
    let (min_d, cx, substeps) = fire(16);
    assert!(substeps >= 12, "only {substeps} contact substeps");
    assert!(min_d >= 0.95, "centrelines came to {min_d:.3}·(r₁+r₂)");
    assert!(cx < 0.5, "the flier ended at x = {cx}, past the fixed fiber");
}

#[test]
fn with_one_contact_substep_the_fast_fiber_tunnels_through() {
    let (_, cx, _) = fire(1);
    assert!(cx > 0.5, "the flier stayed at x = {cx}");
}
