//! A blow-up check that scales with the scene.
//!
//! An absolute speed limit ([`crate::SimParams::blowup_speed`], 10⁴ m/s by default) lets a run at
//! cm/s grow by five orders of magnitude before it stops. Here a run also fails, with the stage and
//! step named, as soon as max |u| exceeds `blowup_factor` (default 100) times the scene's own
//! *speed scale* `U`, taken once, at the first check, as the largest of:
//! - the given [`crate::SimParams::speed_scale`] (m/s) when > 0, else
//! - the speeds the scene prescribes: inflow speeds, moving-wall speeds, fiber drive speeds
//!   (`2πf|A|` of a sinusoid, the fastest leg of a path);
//! - the speeds its forcing can produce over the domain's largest extent `L`: `√(|a|L)` for the
//!   fluid's body acceleration `a` and for each fiber material's gravity net of buoyancy;
//! - the largest fluid and fiber speeds of the initial state.
//!
//! A scene where all of these are zero (fluid at rest, no drive, no forcing) learns `U` as the
//! largest speed of its first [`LEARNING_STEPS`] steps and is checked against it from then on.
//! The bound is a sanity limit, not a physics one: a flow may well exceed its nominal speed,
//! but not by a factor 100.

use crate::error::{SimError, SimResult};
use crate::fibers::{forces::effective_gravity, forces::FiberEnvironment, Drive, FiberSet};
use crate::grid::{Boundary, Face, MacVelocity};
use crate::sim::SimParams;
use serde::{Deserialize, Serialize};

/// Steps over which a scene with no prescribed speed learns its speed scale.
pub const LEARNING_STEPS: u64 = 10;

/// Default `blowup_factor`: 100.
pub fn default_factor() -> f32 {
    100.0
}

/// The speed scale the check uses (kept in the diagnostics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SpeedScale {
    /// `U` (m/s); 0 before the first check.
    pub speed: f32,
    /// Whether `U` is being learned from the first steps (nothing prescribes a speed).
    pub learning: bool,
    /// Whether the scale was set.
    pub set: bool,
}

/// The scene's prescribed speed scale (m/s): the largest of the sources listed in the module doc,
/// 0 when none gives a speed.
pub fn scene_speed_scale(params: &SimParams, fibers: &FiberSet, fluid_vel: &MacVelocity) -> f32 {
    if params.speed_scale > 0.0 {
        return params.speed_scale;
    }
    let mut u = 0.0f32;
    for f in Face::ALL {
        match params.boundaries.get(f) {
            Boundary::Inflow { speed, .. } => u = u.max(speed.abs()),
            Boundary::MovingWall { velocity } => u = u.max(crate::fibers::norm(*velocity)),
            Boundary::Velocity { table: Some(tb), .. } => u = u.max(tb.max_speed()),
            Boundary::Velocity { velocity, .. } => u = u.max(crate::fibers::norm(*velocity)),
            _ => {}
        }
    }
    for c in &fibers.constraints {
        let v = match &c.drive {
            Drive::Pin => 0.0,
            Drive::Sinusoid {
                amplitude, frequency, ..
            } => 2.0 * std::f32::consts::PI * frequency.abs() * crate::fibers::norm(*amplitude),
            Drive::Path { times, points } => times
                .windows(2)
                .zip(points.windows(2))
                .filter(|(t, _)| t[1] > t[0])
                .map(|(t, p)| crate::fibers::dist(p[1], p[0]) / (t[1] - t[0]))
                .fold(0.0, f32::max),
        };
        u = u.max(v);
    }
    let extent = params.grid.extent();
    let len = extent[0].max(extent[1]).max(extent[2]);
    u = u.max((crate::fibers::norm(params.fluid.body_acceleration) * len).sqrt());
    let env = FiberEnvironment {
        extent,
        periodic: params.boundaries.periodic_axes(),
        obstacles: &params.obstacles,
        fluid_density: params.fluid.density,
    };
    for f in 0..fibers.fiber_count() {
        let g = effective_gravity(fibers, f, &params.fibers, &env);
        u = u.max((crate::fibers::norm(g) * len).sqrt());
    }
    let fiber_speed = fibers.vel.iter().map(|v| crate::fibers::norm(*v)).fold(0.0, f32::max);
    u.max(fiber_speed).max(fluid_vel.max_abs())
}

/// Take the speed scale from the scene and its state before its first step (no-op once set).
pub fn set_scale_once(params: &SimParams, fibers: &FiberSet, fluid_vel: &MacVelocity, scale: &mut SpeedScale) {
    if !scale.set {
        let u = scene_speed_scale(params, fibers, fluid_vel);
        *scale = SpeedScale {
            speed: u,
            learning: u <= 0.0,
            set: true,
        };
    }
}

/// Fail when `max_speed` (m/s, the step's largest |u|) exceeds `params.blowup_factor` times the
/// speed scale of [`set_scale_once`] (learned over the first steps when nothing prescribes it).
/// `params.blowup_factor = 0` disables the check.
pub fn check_scaled(
    max_speed: f32,
    params: &SimParams,
    step: u64,
    scale: &mut SpeedScale,
    stage: &'static str,
) -> SimResult<()> {
    if params.blowup_factor <= 0.0 || !scale.set {
        return Ok(());
    }
    if scale.learning {
        scale.speed = scale.speed.max(max_speed);
        scale.learning = step + 1 < LEARNING_STEPS;
        return Ok(());
    }
    let limit = params.blowup_factor * scale.speed;
    if max_speed > limit {
        return Err(SimError::Diverged {
            stage,
            step,
            detail: format!(
                "max |u| = {max_speed:.3e} m/s exceeds {} × the scene's speed scale {:.3e} m/s",
                params.blowup_factor, scale.speed
            ),
        });
    }
    Ok(())
}

/// The same bound on the fibers' speeds (after their integration), once the scale is known.
pub fn check_fiber_speeds(fibers: &FiberSet, params: &SimParams, scale: &SpeedScale) -> Result<(), String> {
    if params.blowup_factor <= 0.0 || !scale.set || scale.learning {
        return Ok(());
    }
    let limit = params.blowup_factor * scale.speed;
    let fastest = fibers.vel.iter().map(|v| crate::fibers::norm(*v)).fold(0.0, f32::max);
    if fastest > limit {
        return Err(format!(
            "fiber speed {fastest:.3e} m/s exceeds {} × the scene's speed scale {:.3e} m/s",
            params.blowup_factor, scale.speed
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridDims;

    #[test]
    fn speed_scale_is_the_fastest_inflow_lid_or_drive() {
        let mut p = SimParams::new(GridDims::new(4, 4, 4, 0.25));
        p.boundaries.set(
            Face::XMin,
            Boundary::MovingWall {
                velocity: [0.0, 0.3, 0.4],
            },
        );
        let mut state = crate::Simulation::new(p.clone()).unwrap().state;
        assert_eq!(scene_speed_scale(&p, &state.fibers, &state.fluid.vel), 0.5);
        let mat = crate::fibers::FiberMaterial::default();
        let f = state
            .fibers
            .add_straight([0.5, 0.5, 0.2], [0.0, 0.0, 1.0], 0.5, 4, mat)
            .unwrap();
        state
            .fibers
            .drive(
                f,
                0,
                Drive::Sinusoid {
                    amplitude: [0.1, 0.0, 0.0],
                    frequency: 2.0,
                    phase: 0.0,
                },
            )
            .unwrap();
        let want = 2.0 * std::f32::consts::PI * 2.0 * 0.1;
        assert!((scene_speed_scale(&p, &state.fibers, &state.fluid.vel) - want).abs() < 1e-6);
    }
}
