//! Setups shared by the coupling tests: a periodic box of fluid at rest in Stokes flow with the
//! light fiber thrown through it, and a stiff rod under the cylinder law. A test that uses this
//! module declares `mod common;` too.
#![allow(dead_code)]
use fiberflow_core::coupling::{DragLaw, Kernel};
use fiberflow_core::fibers::{FiberMaterial, StretchStiffness};
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::GridDims;
use fiberflow_core::SimParams;
use std::f64::consts::PI;

/// A periodic box of `n³` cells of side `dx` (m) holding fluid of ρ = 1 kg/m³ and
/// ν = 10⁻³ m²/s in Stokes flow (advection off: the semi-Lagrangian advection does not conserve
/// momentum to 1e-6), its viscous solve to 1e-8.
pub fn stokes_box(n: usize, dx: f32) -> SimParams {
    let mut p = SimParams::new(GridDims::new(n, n, n, dx));
    p.boundaries = crate::common::periodic_all();
    p.fluid.density = 1.0;
    p.fluid.viscosity = 1e-3;
    p.fluid.advection = AdvectionScheme::None;
    p.fluid.viscosity_solver.tolerance = 1e-8;
    p
}

/// A light fiber (1 g/m, radius 1 mm, axial rigidity 10 N, bending stiffness 10⁻⁶ N·m²) with
/// drag law `drag`, seen through `kernel`.
pub fn light_fiber(drag: DragLaw, kernel: Kernel) -> FiberMaterial {
    FiberMaterial {
        linear_density: 1e-3,
        radius: 1e-3,
        stretch: StretchStiffness::AxialRigidity(10.0),
        bending_stiffness: 1e-6,
        drag,
        kernel,
        ..Default::default()
    }
}

/// A rod of density `rho` (kg/m³) and radius `a` (m) under the cylinder law with the published
/// coefficients, axial rigidity `ea` (N) and bending stiffness `ei` (N·m²).
pub fn cylinder_rod(rho: f64, a: f64, ea: f32, ei: f32) -> FiberMaterial {
    FiberMaterial {
        linear_density: (rho * PI * a * a) as f32,
        radius: a as f32,
        stretch: StretchStiffness::AxialRigidity(ea),
        bending_stiffness: ei,
        drag: DragLaw::Cylinder {
            normal_cd: None,
            tangential_cd: None,
        },
        ..Default::default()
    }
}
