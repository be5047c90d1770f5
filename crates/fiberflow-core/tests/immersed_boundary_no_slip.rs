//! No-slip of the immersed-boundary coupling: a fixed flat plate of pinned straight fibers across
//! a uniform stream (quasi-2D: a channel four cells thick, periodic along the fibers' normal z,
//! Re = Uℓ/ν = 20 on the plate's height ℓ), run to a steady state:
//! - after the forcing, the slip |u(X) − V| at every Lagrangian point is below 1% of the stream
//!   speed;
//! - the flux through the plate's plane over its height is below 1% of the flux it blocks (that
//!   of the undisturbed stream over the same height);
//! - the fluid behind the plate recirculates (u < 0 on the centre line in its wake), as behind a
//!   flat plate normal to a stream at Re = 20 (Saha 2007 and the classic bluff-body wakes);
//! - the force on the plate (`Diagnostics::fiber_force`) is the exchanged impulse over dt;
//! - the run is bitwise the same with 1 and 3 threads, and resumed from a checkpoint.

use fiberflow_core::coupling::{interpolate, CouplingMethod, Kernel};
use fiberflow_core::fibers::FiberMaterial;
use fiberflow_core::grid::{Boundary, Face, GridDims, InflowProfile};
use fiberflow_core::{SimParams, Simulation};

const N: usize = 24; // cells per unit length
const SPEED: f32 = 1.0;
const PLATE: (usize, usize, usize) = (18, 20, 44); // x face, y range (cells)

fn plate_in_a_stream() -> Simulation {
    let dx = 1.0 / N as f32;
    let mut p = SimParams::new(GridDims::new(3 * N, 64, 4, dx));
    p.boundaries.set(
        Face::XMin,
        Boundary::Inflow {
            speed: SPEED,
            profile: InflowProfile::Uniform,
        },
    );
    p.boundaries.set(Face::XMax, Boundary::Outflow);
    for f in [Face::YMin, Face::YMax] {
        p.boundaries.set(f, Boundary::FreeSlip);
    }
    for f in [Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::Periodic);
    }
    let height = (PLATE.2 - PLATE.1) as f32 * dx;
    p.fluid.density = 1.0;
    p.fluid.viscosity = SPEED * height / 20.0;
    p.coupling.method = CouplingMethod::ImmersedBoundary;
    let mut sim = Simulation::new(p).unwrap();
    // Start from the undisturbed stream.
    sim.state.fluid.vel.c[0].iter_mut().for_each(|u| *u = SPEED);
    let fibers = &mut sim.state.fibers;
    for k in 0..4 {
        let root = [PLATE.0 as f32 * dx, PLATE.1 as f32 * dx, (k as f32 + 0.5) * dx];
        let n = PLATE.2 - PLATE.1 + 1;
        let f = fibers
            .add_straight(root, [0.0, 1.0, 0.0], height, n, FiberMaterial::default())
            .unwrap();
        for q in 0..n {
            fibers.pin(f, q).unwrap();
        }
    }
    sim
}

fn dt() -> f32 {
    0.4 / N as f32 / SPEED
}

#[test]
fn fixed_plate_stops_the_stream_and_leaves_a_recirculating_wake() {
    let mut sim = plate_in_a_stream();
    let steps = (5.0 / dt()) as usize; // the stream travels 7.5 plate heights
    for _ in 0..steps {
        sim.step(dt()).unwrap();
    }
    let ib = &sim.diagnostics.immersed_boundary;
    let g = sim.params.grid;
    let u = &sim.state.fluid.vel.c[0];
    // Flux through the plate's plane over its height, against the stream's over the same height.
    let (mut through, mut blocked) = (0.0f64, 0.0f64);
    for k in 0..g.n[2] {
        for j in PLATE.1..PLATE.2 {
            through += u[g.face(0, PLATE.0, j, k)] as f64;
            blocked += SPEED as f64;
        }
    }
    // The wake: the most negative u on the centre line behind the plate.
    let jc = (PLATE.1 + PLATE.2) / 2;
    let back = (PLATE.0 + 1..PLATE.0 + 3 * (PLATE.2 - PLATE.1))
        .map(|i| u[g.face(0, i, jc, 1)])
        .fold(f32::INFINITY, f32::min);
    // The slip left after the projection, at the same points.
    let pts = &sim.workspace.immersed_boundary.points.pos;
    let after_projection = pts
        .iter()
        .map(|x| interpolate(&sim.state.fluid.vel, Kernel::Peskin4, *x, [false, false, true]).0)
        .map(|u| (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt())
        .fold(0.0f32, f32::max);
    println!("slip after the projection {after_projection:.3e} m/s");
    println!(
        "points {}, slip before/after the forcing {:.3e}/{:.3e} m/s, flux through {:.3e} of the blocked, min u behind {back:.3}",
        ib.points,
        ib.max_slip_before,
        ib.max_slip_after,
        through / blocked
    );
    // The force on the plate, per fiber in the diagnostics: downstream, and the exchanged impulse
    // over dt (its drag coefficient 2F/(ρU²ℓ·Lz) printed: the channel blocks 37% of the stream).
    let fx: f64 = sim.diagnostics.fiber_force.iter().map(|f| f[0]).sum();
    let j = sim.diagnostics.coupling.impulse_on_fibers[0];
    let (height, span) = ((PLATE.2 - PLATE.1) as f64 / N as f64, 4.0 / N as f64);
    let cd = 2.0 * fx / (SPEED as f64).powi(2) / (height * span);
    println!("drag coefficient of the plate {cd:.3}");
    assert!((fx * dt() as f64 - j).abs() < 1e-6 * j.abs() && fx > 0.0, "{fx} vs {j}");
    assert_eq!(ib.points, 4 * (PLATE.2 - PLATE.1 + 1));
    assert!(ib.max_slip_after < 0.01 * SPEED as f64, "slip {:e}", ib.max_slip_after);
    assert!(
        (through / blocked).abs() < 0.01,
        "flux through the plate {:.4}",
        through / blocked
    );
    assert!(
        back < -0.05 * SPEED,
        "no recirculation behind the plate: min u = {back}"
    );
}

#[test]
fn plate_in_a_stream_is_bitwise_identical_with_one_and_three_threads() {
    let run = || {
        let mut sim = plate_in_a_stream();
        for _ in 0..15 {
            sim.step(dt()).unwrap();
        }
        (sim.state, sim.diagnostics.coupling)
    };
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let (one, c1) = pool(1).install(run);
    let (three, c3) = pool(3).install(run);
    assert!(
        c1.impulse_on_fibers[0] > 0.0,
        "the stream should push the plate downstream: {c1:?}"
    );
    assert!(
        one.fluid.vel == three.fluid.vel,
        "fluid velocity differs between 1 and 3 threads"
    );
    assert!(one.fluid.pressure == three.fluid.pressure, "pressure differs");
    assert!(c1 == c3, "exchanged impulses differ");
}

#[test]
fn plate_in_a_stream_resumed_from_a_checkpoint_continues_bitwise() {
    use fiberflow_core::checkpoint::Checkpoint;
    let mut whole = plate_in_a_stream();
    let mut resumed = plate_in_a_stream();
    for _ in 0..8 {
        whole.step(dt()).unwrap();
        resumed.step(dt()).unwrap();
    }
    let bytes = Checkpoint::bytes_of(&resumed, "", "plate", dt() as f64);
    let cp = Checkpoint::from_bytes(&bytes).unwrap();
    let mut fresh = plate_in_a_stream();
    fresh.restore(cp.params, cp.state).unwrap();
    for _ in 0..4 {
        whole.step(dt()).unwrap();
        fresh.step(dt()).unwrap();
    }
    assert!(
        !whole.state.immersed_boundary.is_empty(),
        "the forcing keeps its last corrections"
    );
    assert!(whole.state == fresh.state, "the resumed run differs");
}
