//! Plane Poiseuille flow: a body force g along x between no-slip walls y = 0 and y = H
//! (periodic in x and z) reaches u(y) = g·y(H − y)/(2ν); at 32 cells across the steady profile must
//! lie within 1 % (of the peak) of it.
mod common;
use fiberflow_core::grid::{Boundary, Face, GridDims};
use fiberflow_core::{SimParams, Simulation};

#[test]
fn poiseuille_profile_is_parabolic_within_one_percent() {
    let n = 32;
    let h = 1.0f32;
    let dx = h / n as f32;
    let (g, nu) = (1.0f32, 0.1f32);
    let mut p = SimParams::new(GridDims::new(4, n, 2, dx));
    for f in [Face::XMin, Face::XMax, Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::Periodic);
    }
    p.fluid.density = 1.0;
    p.fluid.viscosity = nu;
    p.fluid.body_acceleration = [g, 0.0, 0.0];
    let mut sim = Simulation::new(p).unwrap();
    for _ in 0..600 {
        sim.step(0.05).unwrap(); // ν·dt/dx² = 5: only an implicit solve is stable here
    }
    let d = sim.state.fluid.vel.dims;
    let peak = g * h * h / (8.0 * nu);
    let mut worst = 0.0f32;
    for j in 0..n {
        let y = (j as f32 + 0.5) * dx;
        let exact = g * y * (h - y) / (2.0 * nu);
        let u = sim.state.fluid.vel.c[0][d.face(0, 1, j, 0)];
        worst = worst.max((u - exact).abs() / peak);
    }
    println!("Poiseuille 32 cells: worst error {:.3e} of the peak", worst);
    assert!(worst < 0.01, "worst relative error {worst}");
    // And the velocity is uniform along x and z, with no cross-flow.
    assert!(sim.state.fluid.vel.c[1].iter().all(|v| v.abs() < 1e-4));
}
