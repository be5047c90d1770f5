//! Setting the fibers' state from outside between steps: particle positions (m) and velocities
//! (m/s), so a user can throw a fiber or place it anew. The arrays are the whole fiber set's, in
//! the set's particle order; masses, rest lengths and materials stay as built, so a moved fiber
//! whose segments no longer match their rest lengths is pulled back by its stretch springs.
//!
//! Positions are held to the same rule as a scene's fibers: every particle inside the domain
//! `[0, L]` per axis (to round-off) and outside every obstacle.

use crate::error::{invalid, SimResult};
use crate::observables::check_finite;
use crate::sim::Simulation;

impl Simulation {
    /// Replace every particle's position (m), one row per particle.
    pub fn set_fiber_positions(&mut self, pos: &[[f32; 3]]) -> SimResult<()> {
        self.check_particle_rows("fibers.positions", pos.len())?;
        check_finite("fibers.positions", pos)?;
        let ext = self.params.grid.extent();
        let tol = 1e-6 * ext.iter().cloned().fold(0.0, f32::max);
        for (q, x) in pos.iter().enumerate() {
            if (0..3).any(|a| x[a] < -tol || x[a] > ext[a] + tol) {
                return invalid(format!(
                    "fibers.positions: particle {q} at ({:.4}, {:.4}, {:.4}) m is outside the domain [0, {:.4}] × [0, {:.4}] × [0, {:.4}] m",
                    x[0], x[1], x[2], ext[0], ext[1], ext[2]
                ));
            }
            if let Some(o) = self
                .params
                .obstacles
                .iter()
                .position(|ob| ob.signed_distance(*x) < -1e-6)
            {
                return invalid(format!(
                    "fibers.positions: particle {q} at ({:.4}, {:.4}, {:.4}) m is inside obstacles[{o}]",
                    x[0], x[1], x[2]
                ));
            }
        }
        self.state.fibers.pos.copy_from_slice(pos);
        Ok(())
    }

    /// Replace every particle's velocity (m/s), one row per particle.
    pub fn set_fiber_velocities(&mut self, vel: &[[f32; 3]]) -> SimResult<()> {
        self.check_particle_rows("fibers.velocities", vel.len())?;
        check_finite("fibers.velocities", vel)?;
        self.state.fibers.vel.copy_from_slice(vel);
        Ok(())
    }

    fn check_particle_rows(&self, what: &str, rows: usize) -> SimResult<()> {
        let n = self.state.fibers.pos.len();
        if rows == n {
            Ok(())
        } else {
            invalid(format!(
                "{what} needs one row per particle: shape ({n}, 3) (got {rows} rows)"
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::fibers::{FiberMaterial, FiberSet};
    use crate::grid::{GridDims, Obstacle};
    use crate::sim::{SimParams, Simulation};

    fn sim_with_strand() -> Simulation {
        let mut p = SimParams::new(GridDims::new(8, 8, 8, 0.01));
        p.obstacles.push(Obstacle::Sphere {
            center: [0.07, 0.07, 0.07],
            radius: 0.005,
        });
        let mut sim = Simulation::new(p).unwrap();
        let mut set = FiberSet::default();
        let pos: Vec<[f32; 3]> = (0..4).map(|i| [0.02 + 0.01 * i as f32, 0.04, 0.04]).collect();
        set.add_fiber(&pos, FiberMaterial::default()).unwrap();
        sim.state.fibers = set;
        sim
    }

    /// A fiber thrown with a uniform velocity carries momentum Σ m v, and the set keeps the rows.
    #[test]
    fn assigned_velocities_give_the_momentum_of_the_masses() {
        let mut sim = sim_with_strand();
        let v = [[0.3f32, -0.1, 0.0]; 4];
        sim.set_fiber_velocities(&v).unwrap();
        let total: f32 = sim.state.fibers.mass.iter().sum();
        let px: f32 = sim
            .state
            .fibers
            .mass
            .iter()
            .zip(&sim.state.fibers.vel)
            .map(|(m, v)| m * v[0])
            .sum();
        assert!((px - 0.3 * total).abs() <= 1e-6 * total);
        assert!(sim.set_fiber_velocities(&v[..3]).is_err());
        assert!(sim.set_fiber_velocities(&[[f32::NAN, 0.0, 0.0]; 4]).is_err());
    }

    #[test]
    fn positions_outside_the_domain_or_inside_an_obstacle_are_refused_and_change_nothing() {
        let mut sim = sim_with_strand();
        let before = sim.state.fibers.pos.clone();
        let mut out = before.clone();
        out[2][1] = 0.09;
        let e = sim.set_fiber_positions(&out).unwrap_err().to_string();
        assert!(e.contains("particle 2") && e.contains("outside the domain"), "{e}");
        let mut inside = before.clone();
        inside[3] = [0.07, 0.07, 0.07];
        let e = sim.set_fiber_positions(&inside).unwrap_err().to_string();
        assert!(e.contains("inside obstacles[0]"), "{e}");
        assert_eq!(sim.state.fibers.pos, before);
        let mut moved = before.clone();
        moved[0][2] = 0.05;
        sim.set_fiber_positions(&moved).unwrap();
        assert_eq!(sim.state.fibers.pos, moved);
    }
}
