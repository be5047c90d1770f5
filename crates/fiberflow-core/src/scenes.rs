//! Built-in parameter sets used by the demo, the benchmarks and tests.
use crate::fluid::AdvectionScheme;
use crate::grid::{Boundary, Face, GridDims, InflowProfile, Obstacle};
use crate::sim::SimParams;

/// A smoke-plume-like box of `n³` cells, 1 m wide: a disk-shaped inflow source in the floor
/// (0.5 m/s), an open top, walls elsewhere, a sphere obstacle above the source and an upward
/// body acceleration (buoyancy-like, 0.5 m/s²). Water-like viscosity.
pub fn smoke_plume(n: usize) -> SimParams {
    let dx = 1.0 / n as f32;
    let mut p = SimParams::new(GridDims::new(n, n, n, dx));
    p.boundaries.set(
        Face::YMin,
        Boundary::Inflow {
            speed: 0.5,
            profile: InflowProfile::Disk {
                center: [0.5, 0.0, 0.5],
                radius: 0.15,
            },
        },
    );
    p.boundaries.set(Face::YMax, Boundary::Outflow);
    p.obstacles.push(Obstacle::Sphere {
        center: [0.5, 0.5, 0.5],
        radius: 0.12,
    });
    p.fluid.body_acceleration = [0.0, 0.5, 0.0];
    p.fluid.viscosity = 1e-4;
    p.fluid.advection = AdvectionScheme::SemiLagrangian;
    p
}

/// The time step used with [`smoke_plume`]: CFL ≈ 1 at 1 m/s.
pub fn smoke_plume_dt(n: usize) -> f32 {
    1.0 / n as f32
}
