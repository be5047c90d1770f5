//! Pieces the contact tests and the contact benchmark share: an open environment (periodic, no
//! obstacles, no fluid), fiber parameters with the contact stage on and the penalty force off, and
//! the smallest distance between the centrelines of two fibers, and a dense tangle of straight
//! fibers relaxed to rest.
#![allow(dead_code)]
use fiberflow_core::fibers::contact::{capsule, ContactParams};
use fiberflow_core::fibers::contact::{resolve, ContactWorkspace};
use fiberflow_core::fibers::forces::FiberEnvironment;
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberParams, FiberSet, FiberWorkspace};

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

/// A random tangle of `fibers` straight default fibers of 2 cm and `particles` particles each,
/// random in orientation, their centres uniform in a cube at (0.5, 0.5, 0.5) whose side (3 cm for
/// 256 fibers) grows with the count at constant density (fibers per volume), so that the density
/// of segments within the cube is the same for every count (fibers reaching out of it thin it over
/// a shell of about a fiber's half length); its capsules overlap.
pub fn tangle(fibers: usize, particles: usize) -> FiberSet {
    const LENGTH: f32 = 0.02;
    let side = 0.03 * (fibers as f32 / 256.0).cbrt();
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut set = FiberSet::new();
    let mat = FiberMaterial::default();
    for _ in 0..fibers {
        let (u, v, w) = (r(), r(), r());
        let dir = [u - 0.5, v - 0.5, w - 0.5];
        let len = dir.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-6);
        let half = dir.map(|x| 0.5 * LENGTH * x / len);
        let root: [f32; 3] = std::array::from_fn(|a| 0.5 + side * r() - half[a]);
        set.add_straight(root, dir, LENGTH, particles, mat.clone()).unwrap();
    }
    set
}

/// Remove a tangle's overlaps and relax it with its particles held still: `steps` steps of `dt`
/// of the fiber integrator and the contact stage without gravity, the velocities zeroed after
/// each.
pub fn rest(fibers: &mut FiberSet, env: &FiberEnvironment, steps: usize, dt: f32) {
    let params = contact_params([0.0; 3], ContactParams::default());
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    for s in 0..steps {
        step_uncoupled(fibers, &mut ws, &params, env, s as f64 * dt as f64, dt).unwrap();
        resolve(fibers, &ws, &params, env, dt, &mut cws);
        fibers.vel.iter_mut().for_each(|v| *v = [0.0; 3]);
    }
}
