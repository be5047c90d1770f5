//! Lid-driven cavity at Re = 100 (Ghia, Ghia & Shin 1982): a unit square, quasi-2D (one cell,
//! periodic in z), 64², lid y = 1 moving at U = 1, ν = 0.01, with the default schemes (clamped
//! cubic semi-Lagrangian advection, Crank–Nicolson viscosity). At steady state u along the
//! vertical centreline and v along the horizontal centreline must lie within 0.01·U of Ghia's
//! Tables I/II at every tabulated point. Points on a wall take the wall's own velocity (the lid's
//! or zero), which the no-slip condition imposes there; the grid stores the tangential velocity
//! only half a cell inside.
mod common;
use fiberflow_core::grid::{sample_face, Boundary, Face, GridDims};
use fiberflow_core::{SimParams, Simulation};

#[test]
fn cavity_re100_matches_ghia_centrelines() {
    let n = 64;
    let dx = 1.0 / n as f32;
    let mut p = SimParams::new(GridDims::new(n, n, 1, dx));
    p.boundaries.set(
        Face::YMax,
        Boundary::MovingWall {
            velocity: [1.0, 0.0, 0.0],
        },
    );
    p.boundaries.set(Face::ZMin, Boundary::Periodic);
    p.boundaries.set(Face::ZMax, Boundary::Periodic);
    p.fluid.density = 1.0;
    p.fluid.viscosity = 0.01;
    p.fluid.pressure.tolerance = 1e-6;
    let mut sim = Simulation::new(p).unwrap();
    let dt = 0.5 * dx; // CFL 0.5 at the lid speed
    let periodic = sim.geometry.bc.periodic_axes();
    let mut prev = sim.state.fluid.vel.clone();
    let mut steps = 0;
    loop {
        sim.step(dt).unwrap();
        steps += 1;
        if steps % 200 == 0 {
            let change = sim.state.fluid.vel.c[0]
                .iter()
                .zip(&prev.c[0])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            prev = sim.state.fluid.vel.clone();
            if change < 1e-4 || sim.state.time > 40.0 {
                break;
            }
        }
    }
    let vel = &sim.state.fluid.vel;
    let z = 0.5 * dx;
    let mut worst: f64 = 0.0;
    for row in common::read_csv(include_str!("data/ghia1982_u_vertical_centerline_Re100.csv")) {
        let (y, u_ref) = (row[1] as f32, row[2]);
        let u = sample_face(&vel.c[0], &vel.dims, 0, [0.5, y, z], periodic) as f64;
        let u = if y >= 1.0 {
            1.0
        } else if y <= 0.0 {
            0.0
        } else {
            u
        }; // the walls themselves
        worst = worst.max((u - u_ref).abs());
        assert!((u - u_ref).abs() <= 0.01, "u({y}) = {u:.4}, Ghia {u_ref}");
    }
    for row in common::read_csv(include_str!("data/ghia1982_v_horizontal_centerline_Re100.csv")) {
        let (x, v_ref) = (row[1] as f32, row[2]);
        let v = sample_face(&vel.c[1], &vel.dims, 1, [x, 0.5, z], periodic) as f64;
        let v = if x <= 0.0 || x >= 1.0 { 0.0 } else { v };
        worst = worst.max((v - v_ref).abs());
        assert!((v - v_ref).abs() <= 0.01, "v({x}) = {v:.4}, Ghia {v_ref}");
    }
    println!(
        "cavity Re=100 64²: t = {:.1} s, worst centreline deviation {worst:.4} U",
        sim.state.time
    );
}
