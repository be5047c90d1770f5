//! No pass-through: a slack rope pinned at both ends falls under gravity onto a fixed fiber
//! crossing below it. With contact on, the distance between the two centrelines never falls below
//! 0.95·(r₁ + r₂) at any step; with contact off the rope falls through (so the check can fail).
use fiberflow_core::fibers::contact::{capsule, resolve, ContactParams, ContactWorkspace};
use fiberflow_core::fibers::forces::FiberEnvironment;
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberParams, FiberSet, FiberWorkspace};

const OPEN: FiberEnvironment<'static> = FiberEnvironment {
    extent: [1.0; 3],
    periodic: [true; 3],
    obstacles: &[],
    fluid_density: 0.0,
};

/// Smallest centreline distance between the segments of fibers 0 and 1.
fn centreline_distance(f: &FiberSet) -> f32 {
    let (a, b) = (f.fiber_range(0), f.fiber_range(1));
    let mut m = f32::INFINITY;
    for i in a.start..a.end - 1 {
        for j in b.start..b.end - 1 {
            let (p, q) = (f.pos[i], f.pos[i + 1]);
            let (u, v) = (f.pos[j], f.pos[j + 1]);
            let (s, t) = capsule::closest_parameters(p, q, u, v);
            let d = capsule::lerp(p, q, s);
            let e = capsule::lerp(u, v, t);
            m = m.min(((d[0] - e[0]).powi(2) + (d[1] - e[1]).powi(2) + (d[2] - e[2]).powi(2)).sqrt());
        }
    }
    m
}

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
    let params = FiberParams {
        gravity: [0.0, -9.81, 0.0],
        buoyancy: false,
        penalty_stiffness: 0.0,
        contact: ContactParams {
            enabled: contact,
            ..Default::default()
        },
        ..Default::default()
    };
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let dt = 1e-3;
    let mut min_d = f32::INFINITY;
    for s in 0..400 {
        step_uncoupled(&mut fibers, &mut ws, &params, &OPEN, s as f64 * dt as f64, dt).unwrap();
        if contact {
            resolve(&mut fibers, &ws, &params, &OPEN, dt, &mut cws);
        }
        min_d = min_d.min(centreline_distance(&fibers));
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
