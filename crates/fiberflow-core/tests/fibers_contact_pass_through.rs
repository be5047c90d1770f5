//! No pass-through: a slack rope pinned at both ends falls under gravity onto a fixed fiber
//! crossing below it. With contact on, the distance between the two centrelines never falls below
//! 0.95·(r₁ + r₂) at any step; with contact off the rope falls through (so the check can fail).
mod common;

use common::contact::{centreline_distance, contact_params, DOWN, OPEN};
use fiberflow_core::fibers::contact::{resolve, ContactParams, ContactWorkspace};
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberSet, FiberWorkspace};

/// Returns (smallest centreline distance over the run, final height of the rope's middle − the
/// fixed fiber's height).
fn drop_rope(contact: bool) -> (f32, f32) {
    let mat = FiberMaterial {
        bending_stiffness: 0.0,
        ..Default::default()
    };
    let mut fibers = FiberSet::new();
    // The fixed fiber along z at y = 0.5, every particle pinned.
    let fixed = fibers
        .add_straight([0.5, 0.5, 0.45], [0.0, 0.0, 1.0], 0.1, 21, mat.clone())
        .unwrap();
    for p in 0..21 {
        fibers.pin(fixed, p).unwrap();
    }
    // The rope along x, 2 mm above, 10% longer than its span, pinned at both ends.
    let n = 31;
    let pts: Vec<[f32; 3]> = (0..n)
        .map(|i| [0.45 + 0.1 * i as f32 / (n - 1) as f32, 0.502, 0.5])
        .collect();
    let rest = vec![1.1 * 0.1 / (n - 1) as f32; n - 1];
    let rope = fibers.add_fiber_with_rest_lengths(&pts, &rest, mat).unwrap();
    fibers.pin(rope, 0).unwrap();
    fibers.pin(rope, n - 1).unwrap();
    let mut params = contact_params(DOWN, ContactParams::default());
    params.contact.enabled = contact;
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let dt = 1e-3;
    let mut min_d = f32::INFINITY;
    for s in 0..400 {
        step_uncoupled(&mut fibers, &mut ws, &params, &OPEN, s as f64 * dt as f64, dt).unwrap();
        if contact {
            resolve(&mut fibers, &ws, &params, &OPEN, dt, &mut cws);
        }
        min_d = min_d.min(centreline_distance(&fibers, fixed, rope));
    }
    let mid = fibers.fiber_range(rope).start + n / 2;
    (min_d, fibers.pos[mid][1] - 0.5)
}

#[test]
fn rope_dropped_on_a_fiber_never_comes_closer_than_the_sum_of_radii() {
    let r_sum = 2.0 * FiberMaterial::default().radius;
    let (min_d, height) = drop_rope(true);
    assert!(
        min_d >= 0.95 * r_sum,
        "centrelines came to {min_d:.3e} m (r₁+r₂ = {r_sum:.1e})"
    );
    assert!(
        height > 0.0,
        "the rope's middle ended {height:.3e} m below the fixed fiber"
    );
}

#[test]
fn without_contact_the_same_rope_falls_through_the_fiber() {
    let r_sum = 2.0 * FiberMaterial::default().radius;
    let (min_d, height) = drop_rope(false);
    assert!(min_d < 0.95 * r_sum, "{min_d}");
    assert!(
        height < -5.0 * r_sum,
        "the rope's middle is {height:.3e} m above/below the fiber"
    );
}
