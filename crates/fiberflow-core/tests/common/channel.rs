//! The quasi-2D channel of the cylinder validations and the immersed-boundary bench: a uniform
//! inflow at x = 0, an outflow at the far end, free-slip side walls along y, periodic along z,
//! and the immersed-boundary coupling.
use fiberflow_core::coupling::CouplingMethod;
use fiberflow_core::grid::{Boundary, Face, GridDims, InflowProfile};
use fiberflow_core::SimParams;

/// The channel's parameters on `dims` with inflow `speed` (m/s), fluid `density` (kg/m³) and
/// kinematic `viscosity` (m²/s).
pub fn channel_params(dims: GridDims, speed: f32, density: f32, viscosity: f32) -> SimParams {
    let mut p = SimParams::new(dims);
    let inflow = Boundary::Inflow {
        speed,
        profile: InflowProfile::Uniform,
    };
    p.boundaries.set(Face::XMin, inflow);
    p.boundaries.set(Face::XMax, Boundary::Outflow);
    for f in [Face::YMin, Face::YMax] {
        p.boundaries.set(f, Boundary::FreeSlip);
    }
    for f in [Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::Periodic);
    }
    p.fluid.density = density;
    p.fluid.viscosity = viscosity;
    p.coupling.method = CouplingMethod::ImmersedBoundary;
    p
}
