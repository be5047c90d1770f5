//! A dense tangle at rest stays at rest: a random tangle of 256 stiff default fibers (32 particles
//! each, ω·dt ≫ 1 in bending) is relaxed with its particles held still, then released under
//! gravity in open space for 8 steps. The tangle falls as a whole: no particle moves relative to
//! the mean motion faster than a contact substep allows, `r / (2 dt)`, and every step takes a single
//! contact substep. A correction of the remaining overlap with the particles' masses alone kinks
//! the stiff fibers, which spring back at ~0.2–1 m/s and set every step to the largest number of
//! substeps.
mod common;

use common::contact::{contact_params, rest, tangle, DOWN};
use fiberflow_core::fibers::contact::{resolve, ContactParams, ContactWorkspace};
use fiberflow_core::fibers::forces::FiberEnvironment;
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::FiberWorkspace;

#[test]
fn resting_tangle_of_stiff_fibers_stays_at_rest_in_one_substep() {
    let env = FiberEnvironment {
        extent: [2.0; 3],
        periodic: [true; 3],
        obstacles: &[],
        fluid_density: 0.0,
    };
    let dt = 2e-3;
    let mut fibers = tangle(256, 32);
    rest(&mut fibers, &env, 10, dt);
    let r = fibers.materials[0].radius;
    let params = contact_params(DOWN, ContactParams::default());
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let mut touched = 0;
    for s in 0..8 {
        step_uncoupled(&mut fibers, &mut ws, &params, &env, s as f64 * dt as f64, dt).unwrap();
        let st = resolve(&mut fibers, &ws, &params, &env, dt, &mut cws);
        touched += st.contacts;
        let n = fibers.vel.len() as f32;
        let mean: [f32; 3] = std::array::from_fn(|a| fibers.vel.iter().map(|v| v[a]).sum::<f32>() / n);
        let fastest = fibers
            .vel
            .iter()
            .map(|v| (0..3).map(|a| (v[a] - mean[a]).powi(2)).sum::<f32>().sqrt())
            .fold(0.0f32, f32::max);
        assert!(
            fastest < 0.5 * r / dt,
            "step {s}: a particle moves at {fastest:.3e} m/s relative to the tangle"
        );
        assert_eq!(st.substeps, 1, "step {s}: {} contact substeps", st.substeps);
    }
    assert!(touched > 0, "the tangle had no contacts");
}
