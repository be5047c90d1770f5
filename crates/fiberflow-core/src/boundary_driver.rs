//! Face velocities that vary over a face and in time: a `"velocity"` face driven by a function
//! of position and time, or given point values between steps.
//!
//! A driven face's function `f(points, t)` receives the face's boundary points of u, v and w
//! (concatenated, see [`crate::grid::boundary_values`]) and returns one velocity row (m/s) per
//! point; component `c` of the rows at component `c`'s points is used. It is called before every
//! substep with `t` the time at the substep's end, the time level of the implicit viscosity's
//! Dirichlet data and of the projection's Neumann data. Faces may be set one at a time between
//! steps; with no outflow face the net flux of all the values must vanish to round-off (see
//! [`crate::fluid::net_flux`]) at every substep, or the step is refused.
//!
//! The functions are not state: a checkpoint does not hold them, and a restored simulation goes
//! back to each velocity face's constant or profile until they are set again.

use crate::error::{invalid, SimResult};
use crate::grid::{boundary_values, Boundary, Face, FaceValues, InflowProfile};
use crate::sim::Simulation;
use std::fmt;
use std::sync::Arc;

/// A face's prescribed velocity: `(points (m), t (s)) → velocities (m/s)`, one row per point.
pub type BoundaryFn = Box<dyn FnMut(&[[f32; 3]], f64) -> Result<Vec<[f32; 3]>, String> + Send>;

/// The function driving each face, if any.
#[derive(Default)]
pub struct BoundaryDrivers {
    fns: [Option<BoundaryFn>; 6],
}

impl fmt::Debug for BoundaryDrivers {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let driven: Vec<&str> = Face::ALL
            .iter()
            .filter(|x| self.fns[**x as usize].is_some())
            .map(|x| x.name())
            .collect();
        write!(f, "BoundaryDrivers({driven:?})")
    }
}

impl BoundaryDrivers {
    /// Whether no face is driven.
    pub fn is_empty(&self) -> bool {
        self.fns.iter().all(Option::is_none)
    }
}

impl Simulation {
    /// The boundary points (m) of u, v and w on `face`, concatenated in that order: where a
    /// driving function is evaluated and the rows of [`Simulation::set_boundary_values`] belong.
    pub fn boundary_points(&self, face: Face) -> Vec<[f32; 3]> {
        boundary_values::face_points(&self.params.grid, face).0
    }

    /// Drive `face` by `f`, evaluated before every substep from now on; the face becomes a
    /// `"velocity"` face (no-slip until the first evaluation if it was not one).
    /// On error nothing changes.
    pub fn set_boundary_velocity_fn(&mut self, face: Face, f: BoundaryFn) -> SimResult<()> {
        self.or_restore(face, |sim| {
            sim.make_velocity_face(face)?;
            sim.drivers.fns[face as usize] = Some(f);
            let t = sim.state.time;
            sim.evaluate_driver(face, t)
        })
    }

    /// Set `face`'s velocity at its boundary points, one row (m/s) per point of
    /// [`Simulation::boundary_points`]; it holds until changed (a driving function on the face is
    /// removed). The face becomes a `"velocity"` face.
    /// On error nothing changes.
    pub fn set_boundary_values(&mut self, face: Face, rows: &[[f32; 3]]) -> SimResult<()> {
        self.or_restore(face, |sim| {
            sim.make_velocity_face(face)?;
            sim.drivers.fns[face as usize] = None;
            sim.install_values(face, rows)
        })
    }

    /// Run `op`; if it fails, put the boundaries, the geometry's values and `face`'s driver back.
    fn or_restore(&mut self, face: Face, op: impl FnOnce(&mut Self) -> SimResult<()>) -> SimResult<()> {
        let (params, values) = (self.params.boundaries.clone(), self.geometry.bc.clone());
        let driver = self.drivers.fns[face as usize].take();
        let r = op(self);
        if r.is_err() {
            if self.params.boundaries != params {
                self.set_boundaries(params)?;
            }
            self.geometry.bc = values;
            self.drivers.fns[face as usize] = driver;
        }
        r
    }

    /// Evaluate every driven face at time `t` (s) and check the net flux of a closed box; a no-op
    /// when no face has point values.
    pub(crate) fn drive_boundaries(&mut self, t: f64) -> SimResult<()> {
        let has_values = self
            .geometry
            .bc
            .faces
            .iter()
            .any(|b| matches!(b, Boundary::Velocity { values: Some(_), .. }));
        if !has_values {
            return Ok(());
        }
        for face in Face::ALL {
            if self.drivers.fns[face as usize].is_some() {
                self.evaluate_driver(face, t)?;
            }
        }
        self.check_boundary_flux()
    }

    fn make_velocity_face(&mut self, face: Face) -> SimResult<()> {
        if matches!(self.params.boundaries.get(face), Boundary::Velocity { .. }) {
            return Ok(());
        }
        let mut bc = self.params.boundaries.clone();
        bc.set(
            face,
            Boundary::Velocity {
                velocity: [0.0; 3],
                profile: InflowProfile::Uniform,
                table: None,
                values: None,
            },
        );
        // Rebuilding the geometry drops the other faces' point values: keep them.
        let kept = self.geometry.bc.clone();
        self.set_boundaries(bc)?;
        for f in Face::ALL {
            if let b @ Boundary::Velocity { values: Some(_), .. } = kept.get(f) {
                if matches!(self.params.boundaries.get(f), Boundary::Velocity { .. }) {
                    self.geometry.bc.faces[f as usize] = b.clone();
                }
            }
        }
        Ok(())
    }

    fn evaluate_driver(&mut self, face: Face, t: f64) -> SimResult<()> {
        let points = self.boundary_points(face);
        let f = self.drivers.fns[face as usize].as_mut().expect("a driven face");
        let rows = f(&points, t)
            .map_err(|e| crate::SimError::InvalidParameter(format!("boundary velocity of {}: {e}", face.name())))?;
        self.install_values(face, &rows)
    }

    fn install_values(&mut self, face: Face, rows: &[[f32; 3]]) -> SimResult<()> {
        let what = format!("boundary velocity of {}", face.name());
        crate::observables::check_finite(&what, rows)?;
        let grid = self.params.grid;
        let Some(v) = FaceValues::from_rows(grid, face, rows) else {
            let want = self.boundary_points(face).len();
            return invalid(format!("{what} needs {want} rows of 3 (got {})", rows.len()));
        };
        if let Boundary::Velocity { values, .. } = &mut self.geometry.bc.faces[face as usize] {
            *values = Some(Arc::new(v));
        }
        Ok(())
    }

    /// Without an outflow face, refuse boundary values whose net flux is not zero to round-off.
    fn check_boundary_flux(&self) -> SimResult<()> {
        let bc = &self.geometry.bc;
        crate::validate::check_net_inflow(&self.params.grid, bc, &self.params.obstacles)
            .map_err(|e| crate::SimError::InvalidParameter(e.message))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridDims;
    use crate::SimParams;

    fn uniform(v: [f32; 3]) -> BoundaryFn {
        Box::new(move |pts: &[[f32; 3]], _t: f64| Ok(vec![v; pts.len()]))
    }

    /// A closed box driven with net inflow is refused at the step; bad rows change nothing;
    /// balancing the inflow with the same outflow on the opposite face is accepted.
    #[test]
    fn a_driven_closed_box_with_net_inflow_is_refused_at_the_step() {
        let mut sim = Simulation::new(SimParams::new(GridDims::new(4, 4, 4, 0.25))).unwrap();
        let rows = vec![[0.5, 0.0, 0.0]; sim.boundary_points(Face::XMax).len()];
        assert!(sim.set_boundary_values(Face::XMax, &rows[1..]).is_err());
        assert_eq!(sim.params.boundaries.get(Face::XMax), &Boundary::NoSlip);
        sim.set_boundary_velocity_fn(Face::XMin, uniform([0.5, 0.0, 0.0]))
            .unwrap();
        let e = sim.step(0.01).unwrap_err();
        // 0.5 m/s through 1 m².
        assert!(e.to_string().contains("net 5.0000e-1 m³/s"), "{e}");
        assert_eq!(sim.state.step, 0);
        sim.set_boundary_values(Face::XMax, &rows).unwrap();
        sim.set_boundary_velocity_fn(Face::XMin, uniform([0.5, 0.1, 0.0]))
            .unwrap();
        sim.step(0.01).unwrap();
        let u = &sim.state.fluid.vel.c[0];
        assert_eq!(u[sim.params.grid.face(0, 0, 1, 1)], 0.5);
        assert_eq!(u[sim.params.grid.face(0, 4, 1, 1)], 0.5);
    }
}
