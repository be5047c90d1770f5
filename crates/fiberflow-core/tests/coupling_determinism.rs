//! Determinism: a coupled run (fibers with both kernels and drag laws, pins and drives, tracers,
//! a closed box with an obstacle and gravity) gives bitwise-identical fluid, fibers and tracers
//! with 1 and 2 threads.

use fiberflow_core::coupling::{DragLaw, Kernel};
use fiberflow_core::fibers::{Drive, FiberMaterial};
use fiberflow_core::grid::{GridDims, Obstacle};
use fiberflow_core::{SimParams, SimState, Simulation};

fn run() -> SimState {
    let mut p = SimParams::new(GridDims::new(16, 16, 16, 1.0 / 16.0));
    p.obstacles.push(Obstacle::Sphere {
        center: [0.5, 0.5, 0.4],
        radius: 0.12,
    });
    p.fibers.gravity = [0.0, 0.0, -9.81];
    p.fluid.viscosity = 1e-3;
    p.tracers.count = 3000;
    let mut sim = Simulation::new(p).unwrap();
    let fibers = &mut sim.state.fibers;
    let mats = [
        (Kernel::Trilinear, DragLaw::SlenderBody),
        (Kernel::Peskin4, DragLaw::Constant { c: 1e-4 }),
    ];
    let range = fibers
        .add_strand_grid(
            [0.2, 0.2, 0.9],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [4, 4],
            0.15,
            [0.0, 0.1, -1.0],
            0.3,
            12,
            FiberMaterial::default(),
            true,
        )
        .unwrap();
    for f in range {
        let (kernel, drag) = mats[f % 2];
        fibers.materials[f].kernel = kernel;
        fibers.materials[f].drag = drag;
        if f % 3 == 0 {
            let wave = Drive::Sinusoid {
                amplitude: [0.02, 0.0, 0.0],
                frequency: 3.0,
                phase: f as f32,
            };
            fibers.drive(f, 0, wave.clone()).unwrap();
            fibers.drive(f, 1, wave).unwrap();
        }
    }
    for _ in 0..15 {
        sim.step(0.01).unwrap();
    }
    sim.state
}

#[test]
fn coupled_run_is_bitwise_identical_with_one_and_two_threads() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(run);
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(run);
    assert!(
        one.fluid.vel.max_abs() > 0.0,
        "the fibers should have stirred the fluid"
    );
    assert!(
        one.fluid.vel == two.fluid.vel,
        "fluid velocity differs between 1 and 2 threads"
    );
    assert!(
        one.fibers.pos == two.fibers.pos && one.fibers.vel == two.fibers.vel,
        "fibers differ"
    );
    assert!(one.tracers == two.tracers, "tracers differ");
}
