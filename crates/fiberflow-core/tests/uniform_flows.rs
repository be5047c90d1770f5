//! Flows whose exact solution is uniform, so any deviation is an error of the boundary
//! treatment or of a stage that should be exact on them:
//! - plug flow: uniform inflow U through a channel with free-slip walls and an open outlet stays
//!   exactly `u = U` (no wall drag, no pressure gradient, outflow flux = inflow flux);
//! - a body force g along free-slip walls accelerates the fluid uniformly, `u = g·t`;
//! - a uniform velocity in a periodic box is carried unchanged (Galilean invariance).
use fiberflow_core::grid::{Boundary, Face, GridDims, InflowProfile};
use fiberflow_core::{SimParams, Simulation};

fn max_dev(v: &[f32], want: f32) -> f32 {
    v.iter().fold(0.0f32, |m, &x| m.max((x - want).abs()))
}

#[test]
fn plug_flow_through_free_slip_channel_stays_uniform() {
    let (u0, nu) = (0.3f32, 1e-3f32);
    let mut p = SimParams::new(GridDims::new(32, 12, 12, 0.05));
    p.boundaries.set(
        Face::XMin,
        Boundary::Inflow {
            speed: u0,
            profile: InflowProfile::Uniform,
        },
    );
    p.boundaries.set(Face::XMax, Boundary::Outflow);
    for f in [Face::YMin, Face::YMax, Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::FreeSlip);
    }
    p.fluid.density = 1000.0;
    p.fluid.viscosity = nu;
    let mut sim = Simulation::new(p).unwrap();
    for _ in 0..200 {
        sim.step(0.05).unwrap(); // CFL 0.3
    }
    let vel = &sim.state.fluid.vel;
    let du = max_dev(&vel.c[0], u0);
    let dv = max_dev(&vel.c[1], 0.0);
    let dw = max_dev(&vel.c[2], 0.0);
    println!("plug flow: max |u − U| {du:.2e}, max |v| {dv:.2e}, max |w| {dw:.2e} m/s");
    assert!(
        du < 1e-4 * u0 && dv < 1e-4 * u0 && dw < 1e-4 * u0,
        "plug flow disturbed: {du} {dv} {dw}"
    );
}

#[test]
fn body_force_along_free_slip_walls_accelerates_uniformly() {
    let g = 0.5f32;
    let mut p = SimParams::new(GridDims::new(8, 16, 8, 0.1));
    for f in [Face::XMin, Face::XMax] {
        p.boundaries.set(f, Boundary::Periodic);
    }
    for f in [Face::YMin, Face::YMax, Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::FreeSlip);
    }
    p.fluid.density = 1.0;
    p.fluid.viscosity = 0.01;
    p.fluid.body_acceleration = [g, 0.0, 0.0];
    let mut sim = Simulation::new(p).unwrap();
    for _ in 0..50 {
        sim.step(0.02).unwrap();
    }
    let want = g * sim.state.time as f32;
    let du = max_dev(&sim.state.fluid.vel.c[0], want);
    println!("free-slip acceleration: u = g t = {want} m/s within {du:.2e}");
    assert!(
        du < 1e-5 * want,
        "free-slip walls dragged the flow: max |u − g t| = {du}"
    );
}

#[test]
fn uniform_flow_in_a_periodic_box_is_carried_unchanged() {
    let mut p = SimParams::new(GridDims::new(16, 16, 16, 0.1));
    for f in Face::ALL {
        p.boundaries.set(f, Boundary::Periodic);
    }
    p.fluid.viscosity = 1e-3;
    let u = [0.37f32, -0.21, 0.13];
    let mut sim = Simulation::new(p).unwrap();
    for a in 0..3 {
        sim.state.fluid.vel.c[a].iter_mut().for_each(|v| *v = u[a]);
    }
    for _ in 0..40 {
        sim.step(0.1).unwrap(); // CFL ≈ 0.4 along x
    }
    let dev: Vec<f32> = (0..3).map(|a| max_dev(&sim.state.fluid.vel.c[a], u[a])).collect();
    println!("uniform periodic flow: max deviation {dev:?} m/s");
    assert!(dev.iter().all(|&d| d < 1e-6), "uniform flow changed: {dev:?}");
}
