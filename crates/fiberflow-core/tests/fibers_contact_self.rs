//! Self contact: a rope dropped on the floor coils and piles on it for 2000 steps (no fluid), with
//! a contact margin of 0.1 r. At every step, no two segments of the rope more than `exclusion`
//! apart along it come closer than 0.95·2r; with self collision off the same rope does pass through itself (so the check can
//! fail). `cargo test --release -p fiberflow-core --test fibers_contact_self -- --ignored` runs a
//! rope four times longer for 4000 steps.
mod common;

use common::contact::{contact_params, DOWN};
use fiberflow_core::fibers::contact::{capsule, resolve, ContactParams, ContactWorkspace};
use fiberflow_core::fibers::forces::FiberEnvironment;
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberSet, FiberWorkspace, StretchStiffness};

const FLOOR: FiberEnvironment<'static> = FiberEnvironment {
    extent: [1.0, 2.0, 1.0],
    periodic: [true, false, true],
    obstacles: &[],
    fluid_density: 0.0,
};

/// Smallest distance between the centrelines of segments more than `exclusion` apart.
fn closest_self_approach(x: &[[f32; 3]], exclusion: usize) -> f32 {
    let mut m = f32::INFINITY;
    for i in 0..x.len() - 1 {
        for j in i + exclusion + 1..x.len() - 1 {
            let (s, t) = capsule::closest_parameters(x[i], x[i + 1], x[j], x[j + 1]);
            let (p, q) = (capsule::lerp(x[i], x[i + 1], s), capsule::lerp(x[j], x[j + 1], t));
            m = m.min((0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>().sqrt());
        }
    }
    m
}

/// A rope of `n` particles, 2.9 mm segments, 2 mm radius, dropped as a loose helix from its lower
/// end just above the floor; returns the closest self approach over `steps` steps over 2r and
/// the final height of the rope's top above the floor.
fn drop_rope(n: usize, steps: usize, self_collision: bool) -> (f32, f32) {
    let r = 2e-3f32;
    let mat = FiberMaterial {
        radius: r,
        linear_density: 0.01,
        stretch: StretchStiffness::AxialRigidity(2e3),
        bending_stiffness: 1e-8,
        ..Default::default()
    };
    // A loose helix (radius 5 mm, 0.5 rad and 1.5 mm of rise per particle), so the falling rope
    // lays down in loops.
    let pts: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let phi = 0.5 * i as f32;
            [
                0.5 + 5e-3 * phi.cos(),
                1.5 * r + 1.5e-3 * i as f32,
                0.5 + 5e-3 * phi.sin(),
            ]
        })
        .collect();
    let mut fibers = FiberSet::new();
    fibers.add_fiber(&pts, mat).unwrap();
    let exclusion = 2;
    let params = contact_params(
        DOWN,
        ContactParams {
            self_collision,
            exclusion: exclusion as u32,
            thickness: 0.1 * r,
            ..Default::default()
        },
    );
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let dt = 1e-3;
    let mut closest = f32::INFINITY;
    for s in 0..steps {
        step_uncoupled(&mut fibers, &mut ws, &params, &FLOOR, s as f64 * dt as f64, dt).unwrap();
        resolve(&mut fibers, &ws, &params, &FLOOR, dt, &mut cws);
        closest = closest.min(closest_self_approach(&fibers.pos, exclusion));
    }
    let top = fibers.pos.iter().map(|p| p[1]).fold(0.0, f32::max);
    (closest / (2.0 * r), top)
}

#[test]
fn coiling_rope_never_comes_closer_to_itself_than_its_diameter() {
    let (closest, top) = drop_rope(120, 2000, true);
    assert!(closest >= 0.95, "segments came to {closest:.3}·2r");
    // It has piled on the floor: the top fell from 0.18 m.
    assert!(top < 0.1, "the rope's top is still {top:.3} m up");
}

#[test]
fn without_self_collision_the_coiling_rope_passes_through_itself() {
    let (closest, _) = drop_rope(120, 2000, false);
    assert!(closest < 0.95, "segments kept {closest:.3}·2r");
}

#[test]
#[ignore]
fn long_coiling_rope_never_comes_closer_to_itself_than_its_diameter() {
    let (closest, top) = drop_rope(480, 4000, true);
    assert!(closest >= 0.95, "segments came to {closest:.3}·2r");
    assert!(top < 0.2, "the rope's top is still {top:.3} m up");
}
