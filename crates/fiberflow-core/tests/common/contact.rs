//! Pieces the contact tests and the contact benchmark share: an open environment (periodic, no
//! obstacles, no fluid), fiber parameters with the contact stage on and the penalty force off, and
//! the smallest distance between the centrelines of two fibers.
#![allow(dead_code)]
use fiberflow_core::fibers::contact::{capsule, ContactParams};
use fiberflow_core::fibers::forces::FiberEnvironment;
use fiberflow_core::fibers::{FiberParams, FiberSet};

/// A periodic box of 1 m without obstacles or fluid.
pub const OPEN: FiberEnvironment<'static> = FiberEnvironment {
    extent: [1.0; 3],
    periodic: [true; 3],
    obstacles: &[],
    fluid_density: 0.0,
};

/// Fiber parameters under `gravity` (m/s², no buoyancy) with `contact` enabled and the penalty
/// force off, so that only the contact stage keeps fibers apart.
pub fn contact_params(gravity: [f32; 3], contact: ContactParams) -> FiberParams {
    FiberParams {
        gravity,
        buoyancy: false,
        penalty_stiffness: 0.0,
        contact: ContactParams {
            enabled: true,
            ..contact
        },
        ..Default::default()
    }
}

/// Standard gravity along −y (m/s²).
pub const DOWN: [f32; 3] = [0.0, -9.81, 0.0];

/// Smallest distance (m) between the centreline segments of fibers `a` and `b`.
pub fn centreline_distance(f: &FiberSet, a: usize, b: usize) -> f32 {
    let (ra, rb) = (f.fiber_range(a), f.fiber_range(b));
    let mut m = f32::INFINITY;
    for i in ra.start..ra.end - 1 {
        for j in rb.start..rb.end - 1 {
            let (s, t) = capsule::closest_parameters(f.pos[i], f.pos[i + 1], f.pos[j], f.pos[j + 1]);
            let (p, q) = (
                capsule::lerp(f.pos[i], f.pos[i + 1], s),
                capsule::lerp(f.pos[j], f.pos[j + 1], t),
            );
            m = m.min((0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>().sqrt());
        }
    }
    m
}
