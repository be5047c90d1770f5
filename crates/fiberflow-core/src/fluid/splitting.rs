//! The splitting predictor: how the body forces and the last pressure are arranged around the
//! advection, turning the projected velocity `uⁿ` into the advected and forced `u*` that the
//! viscosity and the projection take next.
//!
//! - [`Splitting::HalfPressure`] (second order; an incremental pressure correction, see
//!   [`forces::half_step_forcing`]): `u −= (dt/2ρ)∇pⁿ⁻¹`, `u += (dt/2)(g + f)` before the advection,
//!   written straight into the advection's input field (the pass that would otherwise copy it);
//!   then the advection, with the same two halves again on each advected row as soon as it is
//!   written, while it is in the cache. The projection then solves for the increment
//!   `pⁿ − pⁿ⁻¹` ([`Predictor::pressure_unknown`]).
//! - [`Splitting::Chorin`] (first order; also the first steps of `HalfPressure`, before a
//!   pressure from earlier steps of similar size exists): the advection, then the whole forcing
//!   `u += dt·(g + f)` on each advected row as it is written, so that what is advected is the
//!   projected (divergence-free, wall-respecting) velocity.
//!
//! Both leave the force-density accumulator cleared. The forcing fused into the advection's rows
//! is, face by face, the same f32 operations as a separate pass after it, so the results are
//! bitwise those of the unfused stages. The step times the predictor as two stages:
//! `body_forces` (the pass before the advection; none under Chorin) and `advection` (with the
//! forcing after it).

use super::advect::{self, AdvectWorkspace};
use super::project::PressureUnknown;
use super::{boundary, forces, FluidGeometry, FluidParams, FluidState, Splitting};
use crate::error::SimResult;
use crate::grid::{FaceMasks, MacVelocity};

/// The splitting one substep runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Predictor {
    half_pressure: bool,
}

impl Predictor {
    /// The predictor for `splitting` at time step `dt`: the half-pressure splitting when asked for
    /// and the stored pressure of `fluid` can serve it ([`FluidState::pressure_usable`]),
    /// Chorin's otherwise.
    pub fn new(splitting: Splitting, fluid: &FluidState, dt: f32) -> Self {
        Self {
            half_pressure: splitting == Splitting::HalfPressure && fluid.pressure_usable(dt),
        }
    }

    /// The splitting this substep runs.
    pub fn splitting(&self) -> Splitting {
        if self.half_pressure {
            Splitting::HalfPressure
        } else {
            Splitting::Chorin
        }
    }

    /// What the projection after this predictor solves for.
    pub fn pressure_unknown(&self) -> PressureUnknown {
        if self.half_pressure {
            PressureUnknown::Increment
        } else {
            PressureUnknown::Pressure
        }
    }

    /// The `body_forces` stage: under the half-pressure splitting, the first halves of the forcing
    /// and of the last pressure impulse, from `fluid.vel` into the advection's input field
    /// `ws.src`; nothing under Chorin's.
    pub fn force_before_advection(
        &self,
        fluid: &FluidState,
        geom: &FluidGeometry,
        params: &FluidParams,
        dt: f32,
        ws: &mut AdvectWorkspace,
    ) {
        if self.half_pressure {
            let (g, rho) = (params.body_acceleration, params.density);
            forces::half_step_forcing(&fluid.vel, &mut ws.src, &fluid.force, &fluid.pressure, geom, g, rho, dt);
        }
    }

    /// The `advection` stage: advect `fluid.vel` by itself over `dt` with `params.advection`, run
    /// the forcing after the advection on each row it writes (the second halves, or Chorin's
    /// whole forcing), then clear the accumulator. Call after [`Self::force_before_advection`].
    /// With `forcing`, also write the whole step's forcing increment per face (both halves,
    /// pressure impulse included; 0 on fixed faces) into `ws.tmp1`, which Crank–Nicolson keeps
    /// out of its explicit half ([`crate::fluid::crank_nicolson`]).
    pub fn advect(
        &self,
        fluid: &mut FluidState,
        geom: &FluidGeometry,
        params: &FluidParams,
        dt: f32,
        ws: &mut AdvectWorkspace,
        forcing: bool,
    ) -> SimResult<()> {
        let FluidState {
            vel, force, pressure, ..
        } = fluid;
        let (g, rho) = (params.body_acceleration, params.density);
        let half = self
            .half_pressure
            .then(|| forces::half_step_rows(force, pressure, geom, g, rho, dt));
        let whole = ForceRows {
            force,
            masks: &geom.masks,
            gravity: g,
            dt,
        };
        let after = |axis: usize, row: usize, out: &mut [f32]| match &half {
            Some(rows) => rows.row(axis, row, out),
            None => whole.row(axis, row, out),
        };
        let source = if self.half_pressure {
            advect::Source::Workspace
        } else {
            advect::Source::Vel
        };
        let periodic = geom.bc.periodic_axes();
        advect::advect(
            vel,
            &geom.masks,
            periodic,
            params.advection,
            dt,
            ws,
            source,
            Some(&after),
        )?;
        if forcing {
            let halves = if self.half_pressure { 2.0 } else { 1.0 };
            advect::for_each_row(&mut ws.tmp1, &|axis, row, o: &mut [f32]| {
                o.fill(0.0);
                after(axis, row, o);
                o.iter_mut().for_each(|v| *v *= halves);
            });
        }
        forces::clear_accumulator(force);
        if self.half_pressure {
            boundary::sync_periodic(vel, &geom.bc);
        }
        Ok(())
    }
}

/// [`forces::apply_body_forces`] as a row kernel: `u += dt·(g_axis + f)` on the non-fixed faces of
/// one face row (the accumulator is cleared afterwards, for the whole field).
struct ForceRows<'a> {
    force: &'a MacVelocity,
    masks: &'a FaceMasks,
    gravity: [f32; 3],
    dt: f32,
}

impl ForceRows<'_> {
    /// Face row `row` (along x) of component `axis`, `out` its values.
    fn row(&self, axis: usize, row: usize, out: &mut [f32]) {
        let base = row * out.len();
        let faces = base..base + out.len();
        let (g, dt) = (self.gravity[axis], self.dt);
        let rows = self.force.c[axis][faces.clone()]
            .iter()
            .zip(&self.masks.fixed[axis][faces]);
        for (o, (&f, &fixed)) in out.iter_mut().zip(rows) {
            let forced = *o + dt * (g + f);
            *o = if fixed == 0 { forced } else { *o };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::advect::AdvectionScheme;
    use crate::grid::{Boundary, CellFlags, DomainBoundaries, Face, GridDims};

    /// A swirling field in a box with a periodic x-axis, a lid and a force density on every face.
    fn case() -> (FluidState, FluidGeometry) {
        let dims = GridDims::new(9, 8, 7, 0.1);
        let mut bc = DomainBoundaries::closed();
        bc.set(Face::XMin, Boundary::Periodic);
        bc.set(Face::XMax, Boundary::Periodic);
        let geom = FluidGeometry::new(CellFlags::all_fluid(dims), bc);
        let mut fl = FluidState::new(dims);
        fl.vel.fill_with(|a, p| (3.0 * p[(a + 1) % 3] + a as f32).sin() * 0.4);
        fl.force.fill_with(|a, p| p[0] - 2.0 * p[2] + a as f32);
        boundary::enforce(&mut fl.vel, &geom.masks, &geom.bc);
        (fl, geom)
    }

    #[test]
    fn chorin_forcing_fused_into_the_advection_equals_the_separate_pass_bitwise() {
        for scheme in [
            AdvectionScheme::SemiLagrangian,
            AdvectionScheme::MacCormack,
            AdvectionScheme::None,
        ] {
            let (fl, geom) = case();
            let params = FluidParams {
                body_acceleration: [0.3, -9.81, 0.1],
                advection: scheme,
                splitting: Splitting::Chorin,
                ..Default::default()
            };
            let dt = 0.02;
            let mut ws = AdvectWorkspace::new(fl.vel.dims);
            let mut fused = fl.clone();
            let predictor = Predictor::new(params.splitting, &fused, dt);
            predictor.force_before_advection(&fused, &geom, &params, dt, &mut ws);
            predictor
                .advect(&mut fused, &geom, &params, dt, &mut ws, false)
                .unwrap();
            let mut plain = fl.clone();
            let periodic = geom.bc.periodic_axes();
            advect::advect(
                &mut plain.vel,
                &geom.masks,
                periodic,
                scheme,
                dt,
                &mut ws,
                advect::Source::Vel,
                None,
            )
            .unwrap();
            let g = params.body_acceleration;
            forces::apply_body_forces(&mut plain.vel, &mut plain.force, &geom.masks, g, dt);
            assert_eq!(predictor.pressure_unknown(), PressureUnknown::Pressure);
            for a in 0..3 {
                assert!(
                    fused.force.c[a].iter().all(|&f| f == 0.0),
                    "{scheme:?}: accumulator cleared"
                );
                let same = fused.vel.c[a]
                    .iter()
                    .zip(&plain.vel.c[a])
                    .all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "{scheme:?}, component {a}");
            }
            // Not a trivial case: the accumulator is non-zero on free faces.
            let changed = fl.force.c[1]
                .iter()
                .zip(&geom.masks.fixed[1])
                .any(|(f, &x)| x == 0 && *f != 0.0);
            assert!(changed);
        }
    }

    #[test]
    fn half_pressure_needs_two_earlier_projections_of_similar_dt() {
        let (mut fl, _) = case();
        let dt = 0.02;
        let split = |fl: &FluidState, dt| Predictor::new(Splitting::HalfPressure, fl, dt).splitting();
        assert_eq!(split(&fl, dt), Splitting::Chorin);
        fl.record_projection(dt);
        assert_eq!(split(&fl, dt), Splitting::Chorin);
        fl.record_projection(dt);
        assert_eq!(split(&fl, dt), Splitting::HalfPressure);
        assert_eq!(split(&fl, 2.0 * dt), Splitting::Chorin);
        assert_eq!(
            Predictor::new(Splitting::Chorin, &fl, dt).splitting(),
            Splitting::Chorin
        );
        fl.velocity_changed();
        assert_eq!(split(&fl, dt), Splitting::Chorin);
    }
}
