//! The incompressible fluid: 3D Navier–Stokes on the MAC grid of [`crate::grid::mac`].
//!
//! `∂u/∂t + (u·∇)u = −∇p/ρ + ν∇²u + g + f`, `∇·u = 0`, split into stages (Stam 1999):
//! body forces ([`forces`]) and advection ([`advect`]), arranged around each other by the
//! pressure splitting ([`splitting`]) → implicit viscosity ([`viscosity`]) → boundary conditions
//! ([`boundary`]) → pressure projection ([`project`]); [`summary`] then reads what the diagnostics
//! and the blow-up check need off the final velocity.
//! [`FluidParams`] are the knobs, [`FluidState`] the fields a checkpoint holds, [`FluidGeometry`]
//! what is derived from the grid, boundaries and obstacles, and [`FluidWorkspace`] the scratch that
//! is rebuilt, never saved.

pub mod advect;
pub mod boundary;
pub mod crank_nicolson;
pub mod forces;
pub(crate) mod linalg;
pub mod net_flux;
pub mod project;
pub mod splitting;
pub mod summary;
pub mod viscosity;

use crate::grid::{CellFlags, DomainBoundaries, FaceMasks, GridDims, MacVelocity};
use serde::{Deserialize, Serialize};

pub use advect::AdvectionScheme;
pub use project::{PressureParams, PressureSolver, SolveStats};
pub use viscosity::ViscosityParams;

/// Fluid parameters (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FluidParams {
    /// Density ρ (kg/m³). Default 1000 (water).
    pub density: f32,
    /// Kinematic viscosity ν (m²/s). Default 1e-6 (water). 0 skips the viscosity stage.
    pub viscosity: f32,
    /// Uniform body acceleration (m/s²), e.g. gravity or a driving pressure gradient. Default 0.
    pub body_acceleration: [f32; 3],
    /// A sinusoidal body acceleration; when set, each step starts by setting `body_acceleration`
    /// to its value at the step's start time ([`crate::forcing_schedule`]). Default none.
    #[serde(default)]
    pub body_oscillation: Option<crate::forcing_schedule::BodyOscillation>,
    /// Advection scheme. Default clamped-cubic semi-Lagrangian.
    pub advection: AdvectionScheme,
    /// Pressure projection.
    pub pressure: PressureParams,
    /// Implicit viscosity solve.
    pub viscosity_solver: ViscosityParams,
    /// How pressure and advection are split. Default `HalfPressure` (second order).
    pub splitting: Splitting,
    /// Time integration of the viscous term. Default Crank–Nicolson.
    #[serde(default)]
    pub viscous_time: crank_nicolson::ViscousTimeScheme,
}

/// Operator splitting of the pressure and the advection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Splitting {
    /// Chorin's projection: advect, then project (first order in time; the original system's).
    Chorin,
    /// Advect the velocity corrected by half of the previous pressure impulse, then project
    /// (second order in time; see [`splitting`] and [`forces::half_step_forcing`]).
    #[default]
    HalfPressure,
}

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            density: 1000.0,
            viscosity: 1e-6,
            body_acceleration: [0.0; 3],
            body_oscillation: None,
            advection: AdvectionScheme::default(),
            pressure: PressureParams::default(),
            viscosity_solver: ViscosityParams::default(),
            splitting: Splitting::default(),
            viscous_time: Default::default(),
        }
    }
}

/// The fluid's mutable fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FluidState {
    /// Face velocities (m/s).
    pub vel: MacVelocity,
    /// Cell-centred pressure (Pa), also the projection's warm start.
    pub pressure: Vec<f32>,
    /// Force-density accumulator on faces (m/s²): coupling and users add to it; the body-force
    /// stage applies it and clears it.
    pub force: MacVelocity,
    /// Time step (s) of the projection that produced `pressure`; 0 when there is none.
    #[serde(default)]
    pub pressure_dt: f32,
    /// Consecutive steps of similar dt since the velocity was last set from outside the solver;
    /// the second-order splitting trusts `pressure` only from the second such step on.
    #[serde(default)]
    pub pressure_steps: u32,
}

impl FluidState {
    /// A fluid at rest on `dims`.
    pub fn new(dims: GridDims) -> Self {
        Self {
            vel: MacVelocity::zeros(dims),
            pressure: vec![0.0; dims.cells()],
            force: MacVelocity::zeros(dims),
            pressure_dt: 0.0,
            pressure_steps: 0,
        }
    }
    /// Call after editing `vel` directly: the stored pressure no longer describes the flow, so
    /// the second-order splitting restarts from plain projection steps.
    pub fn velocity_changed(&mut self) {
        self.pressure_dt = 0.0;
        self.pressure_steps = 0;
    }
    /// Whether the stored pressure can serve the second-order splitting at time step `dt`:
    /// it must come from at least two earlier steps of similar size (within 1.5×).
    pub fn pressure_usable(&self, dt: f32) -> bool {
        self.pressure_steps >= 2 && self.pressure_dt > 0.0 && (dt / self.pressure_dt - 1.0).abs() < 0.5
    }
    /// Record a completed projection at time step `dt`.
    pub fn record_projection(&mut self, dt: f32) {
        let similar = self.pressure_dt > 0.0 && (dt / self.pressure_dt - 1.0).abs() < 0.5;
        self.pressure_steps = if similar {
            self.pressure_steps.saturating_add(1)
        } else {
            1
        };
        self.pressure_dt = dt;
    }
    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        4 * (self.vel.c.iter().map(Vec::len).sum::<usize>() * 2 + self.pressure.len())
    }
}

/// Derived geometry: solid cells, fixed faces and the boundaries they were built from. Built
/// whole from the boundaries and the cell flags and never edited: a simulation derives it from
/// its parameters, which hold the boundaries (change them with `Simulation::set_boundaries`).
#[derive(Clone, Debug)]
pub struct FluidGeometry {
    /// Solid and fluid cells.
    pub flags: CellFlags,
    /// Fixed faces and their lists.
    pub masks: FaceMasks,
    /// The boundaries `masks` was built from (a copy of the simulation's `params.boundaries`).
    pub bc: DomainBoundaries,
}

impl FluidGeometry {
    /// The geometry of `flags` under the boundaries `bc`.
    pub fn new(flags: CellFlags, bc: DomainBoundaries) -> Self {
        let masks = FaceMasks::build(&flags, &bc);
        Self { flags, masks, bc }
    }
    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.flags.solid.len() + self.masks.fixed.iter().map(Vec::len).sum::<usize>()
    }
}

/// Fluid scratch.
#[derive(Debug)]
pub struct FluidWorkspace {
    /// Scratch face fields of the advection (lent to the viscosity).
    pub advect: advect::AdvectWorkspace,
    /// Stencil tables of the viscosity solve.
    pub viscosity: viscosity::ViscosityWorkspace,
    /// Scratch of the pressure solve.
    pub pressure: project::PressureWorkspace,
}

impl FluidWorkspace {
    /// Scratch sized for `geom`.
    pub fn new(geom: &FluidGeometry) -> Self {
        Self {
            advect: advect::AdvectWorkspace::new(geom.flags.dims),
            viscosity: viscosity::ViscosityWorkspace::default(),
            pressure: project::PressureWorkspace::new(&geom.flags, &geom.masks, &geom.bc),
        }
    }
    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.advect.bytes() + self.viscosity.bytes() + self.pressure.bytes()
    }
}
