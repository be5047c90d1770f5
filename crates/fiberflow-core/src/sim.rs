//! [`Simulation::step`]: the stage list of one time step, top to bottom.
//!
//! Order (forces on both systems first, then each system integrated):
//! 1. `fiber_forces` — elastic, gravity/buoyancy and penalty forces on fiber particles;
//! 2. `coupling` — drag `f = c(u(x) − v)` between fluid and fibers; impulses on the fibers and the
//!    equal and opposite force density on the fluid faces;
//! 3. `body_forces` — uniform acceleration + force-density accumulator on the fluid;
//! 4. `advection`, 5. `viscosity`, 6. `boundary`, 7. `pressure` — the fluid solve;
//! 8. `fiber_integrate` — fiber positions and velocities;
//! 9. `tracers` — massless markers through the new velocity.
//!
//! With `max_cfl > 0` a step is split into equal substeps so that each stays under that CFL number.

use crate::coupling::{CouplingParams, CouplingStats};
use crate::error::{invalid, SimError, SimResult};
use crate::fibers::{forces::FiberEnvironment, FiberParams, FiberSet};
use crate::fluid::{self, FluidGeometry, FluidParams, FluidState, FluidWorkspace, SolveStats};
use crate::grid::{CellFlags, DomainBoundaries, GridDims, Obstacle};
use crate::timing::StageTimes;
use crate::tracers::{TracerParams, TracerSet};
use serde::{Deserialize, Serialize};

/// Everything that defines a simulation and is not state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    pub grid: GridDims,
    pub boundaries: DomainBoundaries,
    pub obstacles: Vec<Obstacle>,
    pub fluid: FluidParams,
    pub coupling: CouplingParams,
    /// Fiber gravity, penalty and integrator.
    pub fibers: FiberParams,
    /// Tracer count, seed, integrator and source.
    pub tracers: TracerParams,
    /// CFL number that triggers substepping; 0 disables it. Default 0.
    pub max_cfl: f32,
    /// Largest speed (m/s) considered physical; above it the step fails as a blow-up. Default 1e4.
    pub blowup_speed: f32,
}

impl SimParams {
    pub fn new(grid: GridDims) -> Self {
        Self {
            grid,
            boundaries: DomainBoundaries::closed(),
            obstacles: Vec::new(),
            fluid: FluidParams::default(),
            coupling: CouplingParams::default(),
            fibers: FiberParams::default(),
            tracers: TracerParams::default(),
            max_cfl: 0.0,
            blowup_speed: 1e4,
        }
    }
    /// Check ranges; the message names the parameter.
    pub fn validate(&self) -> SimResult<()> {
        let g = &self.grid;
        if !(g.dx > 0.0 && g.dx.is_finite()) {
            return invalid(format!("grid.dx must be > 0 (got {})", g.dx));
        }
        if g.n.contains(&0) {
            return invalid(format!(
                "grid.resolution must be ≥ 1 cell on every axis (got {:?})",
                g.n
            ));
        }
        if !(self.fluid.density > 0.0 && self.fluid.density.is_finite()) {
            return invalid(format!("fluid.density must be > 0 (got {})", self.fluid.density));
        }
        if !(self.fluid.viscosity >= 0.0 && self.fluid.viscosity.is_finite()) {
            return invalid(format!("fluid.viscosity must be ≥ 0 (got {})", self.fluid.viscosity));
        }
        if !(self.fluid.pressure.tolerance > 0.0) {
            return invalid(format!(
                "fluid.pressure.tolerance must be > 0 (got {})",
                self.fluid.pressure.tolerance
            ));
        }
        if self.fluid.pressure.max_iterations == 0 {
            return invalid("fluid.pressure.max_iterations must be ≥ 1");
        }
        if !(self.max_cfl >= 0.0) {
            return invalid(format!("max_cfl must be ≥ 0 (got {})", self.max_cfl));
        }
        self.boundaries.validate().map_err(SimError::InvalidParameter)?;
        self.fibers.validate()?;
        self.tracers.validate()?;
        Ok(())
    }
}

/// All mutable state: exactly what a checkpoint needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    pub fluid: FluidState,
    pub fibers: FiberSet,
    pub tracers: TracerSet,
}

/// Figures of the last step.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Max |∇·u| after projection (1/s).
    pub max_divergence: f64,
    /// Kinetic energy ½ρ∫|u|² (J), faces weighted by dx³.
    pub kinetic_energy: f64,
    /// Fluid momentum ρ∫u (kg·m/s).
    pub momentum: [f64; 3],
    /// CFL number dt·max|u|/dx of the last (sub)step.
    pub cfl: f64,
    /// Substeps taken in the last step.
    pub substeps: usize,
    /// Last pressure solve.
    pub pressure: SolveStats,
    /// Viscosity CG iterations (sum over components) in the last substep.
    pub viscosity_iterations: usize,
    /// Impulses exchanged by the coupling over the last step (summed over substeps).
    pub coupling: CouplingStats,
    /// Fiber momentum Σ m v (kg·m/s) after the last step.
    pub fiber_momentum: [f64; 3],
    /// Tracers respawned in the last step.
    pub tracers_respawned: usize,
}

/// A simulation: parameters, state, derived geometry, scratch and timers.
pub struct Simulation {
    pub params: SimParams,
    pub state: SimState,
    pub geometry: FluidGeometry,
    pub workspace: FluidWorkspace,
    pub timers: StageTimes,
    pub diagnostics: Diagnostics,
}

impl Simulation {
    pub fn new(params: SimParams) -> SimResult<Self> {
        params.validate()?;
        let flags = CellFlags::from_obstacles(params.grid, &params.obstacles);
        if flags.fluid_cells() == 0 {
            return invalid("obstacles fill the whole domain: no fluid cell is left");
        }
        let geometry = FluidGeometry::new(flags, params.boundaries.clone());
        let workspace = FluidWorkspace::new(&geometry);
        let mut state = SimState {
            time: 0.0,
            step: 0,
            fluid: FluidState::new(params.grid),
            fibers: FiberSet::default(),
            tracers: TracerSet::default(),
        };
        fluid::boundary::enforce(&mut state.fluid.vel, &geometry.masks, &geometry.bc);
        Ok(Self {
            params,
            state,
            geometry,
            workspace,
            timers: StageTimes::default(),
            diagnostics: Diagnostics::default(),
        })
    }

    /// Rebuild derived geometry after `params.boundaries` or `params.obstacles` changed.
    pub fn rebuild_geometry(&mut self) -> SimResult<()> {
        self.params.validate()?;
        let flags = CellFlags::from_obstacles(self.params.grid, &self.params.obstacles);
        self.geometry = FluidGeometry::new(flags, self.params.boundaries.clone());
        self.workspace = FluidWorkspace::new(&self.geometry);
        Ok(())
    }

    /// Heap bytes of fluid state + derived geometry + all fluid solver workspace.
    pub fn fluid_bytes(&self) -> usize {
        self.state.fluid.bytes() + self.geometry.bytes() + self.workspace.bytes()
    }

    /// Advance by `dt` seconds (split into substeps when `max_cfl` asks for it).
    pub fn step(&mut self, dt: f32) -> SimResult<&Diagnostics> {
        // Run the whole step on a worker of the current rayon pool: called from outside the pool,
        // every parallel loop would otherwise be injected into it and waited for from here (a
        // cross-thread hand-off per loop, hundreds per step).
        if rayon::current_thread_index().is_none() {
            rayon::scope(|_| self.step_in_pool(dt))?;
            return Ok(&self.diagnostics);
        }
        self.step_in_pool(dt)?;
        Ok(&self.diagnostics)
    }

    fn step_in_pool(&mut self, dt: f32) -> SimResult<()> {
        if !(dt > 0.0 && dt.is_finite()) {
            return invalid(format!("dt must be > 0 (got {dt})"));
        }
        let dx = self.params.grid.dx;
        let substeps = if self.params.max_cfl > 0.0 {
            let cfl = dt * self.state.fluid.vel.max_abs() / dx;
            ((cfl / self.params.max_cfl).ceil() as usize).clamp(1, 1000)
        } else {
            1
        };
        self.timers.begin_step();
        let h = dt / substeps as f32;
        self.diagnostics.coupling = CouplingStats::default();
        self.diagnostics.tracers_respawned = 0;
        for _ in 0..substeps {
            self.substep(h)?;
        }
        self.state.step += 1;
        self.diagnostics.substeps = substeps;
        self.update_diagnostics();
        Ok(())
    }

    fn substep(&mut self, dt: f32) -> SimResult<()> {
        let Simulation {
            params,
            state,
            geometry,
            workspace,
            timers,
            diagnostics,
        } = self;
        let periodic = geometry.bc.periodic_axes();
        let fl = &mut state.fluid;
        let step = state.step;
        let time = state.time;
        let fiber_env = FiberEnvironment {
            extent: params.grid.extent(),
            periodic,
            obstacles: &params.obstacles,
            fluid_density: params.fluid.density,
        };

        timers.time("fiber_forces", || {
            crate::fibers::forces::compute_forces(&mut state.fibers, &params.fibers, &fiber_env)
        });
        let exchanged = timers.time("coupling", || {
            crate::coupling::couple(
                &mut state.fibers,
                &fl.vel,
                &mut fl.force,
                &geometry.masks,
                &params.coupling,
                periodic,
                params.fluid.density,
                params.fluid.viscosity,
                dt,
            )
        });
        diagnostics.coupling.accumulate(&exchanged);
        // Second-order splitting: half of the previous pressure impulse and half of the body
        // forces before the advection, the other halves after it; Chorin splitting: the body
        // forces after the advection (see fluid::forces).
        let half_pressure = params.fluid.splitting == fluid::Splitting::HalfPressure && fl.pressure_usable(dt);
        let (g, rho) = (params.fluid.body_acceleration, params.fluid.density);
        if half_pressure {
            // The first halves, written straight into the advection's input field.
            timers.time("body_forces", || {
                fluid::forces::half_step_forcing(
                    &fl.vel,
                    &mut workspace.advect.src,
                    &fl.force,
                    &fl.pressure,
                    geometry,
                    g,
                    rho,
                    dt,
                )
            });
        }
        {
            // The second halves run on each advected row as soon as it is written.
            let rows =
                half_pressure.then(|| fluid::forces::half_step_rows(&fl.force, &fl.pressure, geometry, g, rho, dt));
            let hook = |axis: usize, row: usize, out: &mut [f32]| {
                if let Some(r) = &rows {
                    r.row(axis, row, out)
                }
            };
            let source = if half_pressure {
                fluid::advect::Source::Workspace
            } else {
                fluid::advect::Source::Vel
            };
            timers.time("advection", || {
                fluid::advect::advect(
                    &mut fl.vel,
                    &geometry.masks,
                    periodic,
                    params.fluid.advection,
                    dt,
                    &mut workspace.advect,
                    source,
                    rows.is_some().then_some(&hook as &fluid::advect::RowHook<'_>),
                )
            })?;
        }
        timers.time("body_forces", || {
            if half_pressure {
                fluid::forces::clear_accumulator(&mut fl.force);
                fluid::boundary::sync_periodic(&mut fl.vel, &geometry.bc);
            } else {
                // Chorin splitting: the whole forcing after the advection, so that what is advected
                // is the projected (divergence-free, wall-respecting) velocity.
                fluid::forces::apply_body_forces(&mut fl.vel, &mut fl.force, &geometry.masks, g, dt)
            }
        });
        diagnostics.viscosity_iterations = timers.time("viscosity", || {
            fluid::viscosity::diffuse(
                &mut fl.vel,
                &geometry.masks,
                &geometry.bc,
                params.fluid.viscosity,
                dt,
                &params.fluid.viscosity_solver,
                &mut workspace.advect,
                &mut workspace.viscosity,
            )
        })?;
        timers.time("boundary", || {
            fluid::boundary::enforce(&mut fl.vel, &geometry.masks, &geometry.bc)
        });
        diagnostics.pressure = timers.time("pressure", || {
            // After the predictor's two halves the projection solves for the pressure increment.
            let unknown = if half_pressure {
                fluid::project::PressureUnknown::Increment
            } else {
                fluid::project::PressureUnknown::Pressure
            };
            fluid::project::project_with(
                &mut fl.vel,
                &mut fl.pressure,
                &geometry.flags,
                &geometry.masks,
                &geometry.bc,
                params.fluid.density,
                dt,
                &params.fluid.pressure,
                &mut workspace.pressure,
                unknown,
            )
        })?;
        fl.record_projection(dt);
        // One pass over the final velocity: blow-up check, CFL, energy, momentum, divergence.
        let summary = timers.time("diagnostics", || {
            fluid::summary::summarize(&fl.vel, &geometry.flags, periodic, params.fluid.density)
        });
        let max_speed = check_speed(summary.max_abs, params.blowup_speed, "pressure", step)?;
        diagnostics.kinetic_energy = summary.kinetic_energy;
        diagnostics.momentum = summary.momentum;
        diagnostics.max_divergence = summary.max_divergence;
        // The velocity is final for this substep (the stages below do not touch it).
        diagnostics.cfl = (dt * max_speed / params.grid.dx) as f64;
        timers
            .time("fiber_integrate", || {
                crate::fibers::integrate::integrate(&mut state.fibers, &params.fibers, &fiber_env, time, dt)
            })
            .and_then(|()| state.fibers.check_speed(params.blowup_speed))
            .map_err(|detail| SimError::Diverged {
                stage: "fiber_integrate",
                step,
                detail,
            })?;
        diagnostics.tracers_respawned += timers.time("tracers", || {
            crate::tracers::advance(
                &mut state.tracers,
                &params.tracers,
                &fl.vel,
                &geometry.flags,
                &geometry.bc,
                dt,
            )
        });
        state.time += dt as f64;
        Ok(())
    }

    fn update_diagnostics(&mut self) {
        // The fluid's figures were taken off the final velocity by the last substep.
        self.diagnostics.fiber_momentum = self.state.fibers.momentum();
    }
}

/// Fail with the stage's name if any velocity is NaN/Inf (`m` is `None`) or above `limit` m/s;
/// else the largest |u| (m/s), `m`, as taken by the diagnostics pass.
fn check_speed(m: Option<f32>, limit: f32, stage: &'static str, step: u64) -> SimResult<f32> {
    let bad = m.is_none();
    let m = m.unwrap_or(f32::NAN);
    if bad || !(m <= limit) {
        return Err(SimError::Diverged {
            stage,
            step,
            detail: if bad {
                "velocity became NaN/Inf".into()
            } else {
                format!("max |u| = {m:.3e} m/s exceeds {limit:.1e} m/s")
            },
        });
    }
    Ok(m)
}
