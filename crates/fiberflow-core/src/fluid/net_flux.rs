//! Net volume flux through the domain boundary, as the pressure projection sees it.
//!
//! In a box with no open (outflow) face the pressure Poisson problem is pure Neumann, and it has a
//! solution only when the prescribed normal velocities add up to zero net flux (the discrete form
//! of ∮ u·n dA = ∫ ∇·u dV = 0). A box fed through an inflow face with nowhere for the fluid to go
//! leaves a divergence the solve cannot remove while it still reports convergence.
//!
//! The sum visits every boundary face of every domain face with a prescribed normal velocity,
//! skipping faces whose interior cell is solid (the projection does not count flux into an
//! obstacle), in f64, without building the grid: a face's flux is `u_in·dx²` with `u_in` the
//! velocity into the domain from [`DomainBoundaries::wall_velocity`].

use crate::grid::{DomainBoundaries, Face, GridDims, Obstacle};

/// Volume flux into the domain (m³/s) through each of the six faces, and the sum of |flux| over
/// all boundary faces (m³/s, the scale for round-off).
pub fn boundary_inflow(grid: &GridDims, bc: &DomainBoundaries, obstacles: &[Obstacle]) -> ([f64; 6], f64) {
    let mut per_face = [0.0f64; 6];
    let mut gross = 0.0f64;
    let extent = grid.extent();
    let area = f64::from(grid.dx) * f64::from(grid.dx);
    for f in Face::ALL {
        if !bc.get(f).prescribes_inflow() {
            continue;
        }
        let axis = f.axis();
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        let layer = if f.side() == 0 { 0 } else { grid.n[axis] };
        let cell_layer = if f.side() == 0 { 0 } else { grid.n[axis] - 1 };
        let sign = if f.side() == 0 { 1.0 } else { -1.0 };
        for q in 0..grid.n[a2] {
            for p in 0..grid.n[a1] {
                let mut idx = [0usize; 3];
                idx[axis] = cell_layer;
                idx[a1] = p;
                idx[a2] = q;
                let c = grid.cell_pos(idx[0], idx[1], idx[2]);
                if obstacles.iter().any(|o| o.contains(c)) {
                    continue;
                }
                idx[axis] = layer;
                let pos = grid.face_pos(axis, idx[0], idx[1], idx[2]);
                let u = f64::from(bc.wall_velocity(f, axis, pos, extent));
                per_face[f as usize] += sign * u * area;
                gross += u.abs() * area;
            }
        }
    }
    (per_face, gross)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Boundary, InflowProfile};

    #[test]
    fn a_uniform_inflow_brings_speed_times_area() {
        let g = GridDims::new(4, 5, 6, 0.1);
        let mut bc = DomainBoundaries::closed();
        bc.set(
            Face::XMin,
            Boundary::Inflow {
                speed: 2.0,
                profile: InflowProfile::Uniform,
            },
        );
        let (per_face, gross) = boundary_inflow(&g, &bc, &[]);
        // 2 m/s over 0.5 m × 0.6 m.
        assert!((per_face[0] - 0.6).abs() < 1e-6, "{per_face:?}");
        assert!((gross - 0.6).abs() < 1e-6);
        assert_eq!(per_face[1..], [0.0; 5]);
    }

    #[test]
    fn faces_in_front_of_an_obstacle_carry_no_flux() {
        let g = GridDims::new(4, 4, 4, 0.25);
        let mut bc = DomainBoundaries::closed();
        bc.set(
            Face::XMax,
            Boundary::Inflow {
                speed: 1.0,
                profile: InflowProfile::Uniform,
            },
        );
        // A slab covering the last layer of cells on the lower half in y.
        let slab = Obstacle::Box {
            min: [0.8, 0.0, 0.0],
            max: [1.0, 0.5, 1.0],
        };
        let (per_face, _) = boundary_inflow(&g, &bc, &[slab]);
        // Half of the 1 m² face is open; x_max inflow points in −x, i.e. into the domain.
        assert!((per_face[1] - 0.5).abs() < 1e-6, "{per_face:?}");
    }
}
