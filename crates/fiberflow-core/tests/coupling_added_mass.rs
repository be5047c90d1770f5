//! Added mass of a rod in still fluid, two-way coupled under the cylinder law.
//!
//! A buoyant rod (ρ_f = 500 kg/m³ in water) released from rest: over the first step the drag is
//! nil (no relative velocity yet), so the rod's acceleration is its net weight over its inertia.
//! Broadside that inertia is its mass plus the added mass ρπa² per unit length (C_a = 1 for a
//! circular cylinder, Lamb §68), and the rod rises at g(ρ − ρ_f)/(ρ_f + ρ) = g/3; along its axis
//! there is no added mass and it rises at g(ρ − ρ_f)/ρ_f = g. Both within 0.5%; with `added_mass`
//! off, broadside also at g.

mod common;
mod common_coupling;
use fiberflow_core::fibers::FiberMaterial;
use fiberflow_core::grid::GridDims;
use fiberflow_core::{SimParams, Simulation};

const RHO: f64 = 1000.0;
const RHO_F: f64 = 500.0;
const A: f64 = 2e-3;
const G: f64 = 9.81;
const DT: f32 = 1e-3;

/// A rod along `dir` in a periodic box of water at rest; its mean vertical velocity after one
/// step of `DT`, over `g·DT`.
fn first_step_acceleration(dir: [f32; 3], added_mass: Option<bool>) -> f64 {
    let mut p = SimParams::new(GridDims::new(16, 16, 16, 0.01));
    p.boundaries = common::periodic_all();
    p.fluid.density = RHO as f32;
    p.fluid.viscosity = 1e-6;
    p.fibers.gravity = [0.0, 0.0, -G as f32];
    p.fibers.penalty_stiffness = 0.0;
    p.blowup_factor = 0.0;
    let mut sim = Simulation::new(p).unwrap();
    let mat = FiberMaterial {
        added_mass,
        ..common_coupling::cylinder_rod(RHO_F, A, 1e3, 1e-4)
    };
    let root = [0.08 - 0.04 * dir[0], 0.08 - 0.04 * dir[1], 0.08 - 0.04 * dir[2]];
    sim.state.fibers.add_straight(root, dir, 0.08, 17, mat).unwrap();
    sim.step(DT).unwrap();
    let f = &sim.state.fibers;
    f.vel.iter().map(|v| v[2] as f64).sum::<f64>() / f.vel.len() as f64 / (G * DT as f64)
}

#[test]
fn a_buoyant_rod_accelerates_broadside_with_its_added_mass() {
    let broadside = first_step_acceleration([1.0, 0.0, 0.0], None);
    let axial = first_step_acceleration([0.0, 0.0, 1.0], None);
    let without = first_step_acceleration([1.0, 0.0, 0.0], Some(false));
    let want_broadside = (RHO - RHO_F) / (RHO_F + RHO);
    let want_axial = (RHO - RHO_F) / RHO_F;
    eprintln!("a/g: broadside {broadside:.4} (want {want_broadside:.4}), axial {axial:.4} (want {want_axial:.4}), broadside without added mass {without:.4}");
    assert!((broadside / want_broadside - 1.0).abs() < 5e-3, "{broadside}");
    assert!((axial / want_axial - 1.0).abs() < 5e-3, "{axial}");
    assert!((without / want_axial - 1.0).abs() < 5e-3, "{without}");
}
