//! Momentum of the immersed-boundary coupling:
//! - one forcing stage on a stirred fluid, fibers moving through it (a periodic box, and a closed
//!   box with a fiber against a wall): the fluid's momentum change, summed from the faces
//!   independently of the stage's bookkeeping, equals the impulse reported on the fluid to 1e-6
//!   relative, and the impulses the fibers' particles receive are equal and opposite to what the
//!   fluid and the walls took, to 1e-6 relative;
//! - heavy fibers thrown through a fluid at rest (periodic box, Stokes flow): in every step the
//!   reported exchange cancels to 1e-6 relative, and fluid + fibers keep their total momentum to
//!   1e-5 relative over 100 steps while the fibers hand a large part of it to the fluid.

use fiberflow_core::coupling::immersed_boundary::{force_with, ImmersedBoundaryWorkspace};
use fiberflow_core::coupling::{CouplingMethod, CouplingParams};
use fiberflow_core::fibers::{FiberMaterial, FiberSet};
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::{Boundary, CellFlags, DomainBoundaries, Face, FaceMasks, GridDims, MacVelocity};
use fiberflow_core::{SimParams, Simulation};

fn periodic_all() -> DomainBoundaries {
    let mut bc = DomainBoundaries::closed();
    for f in Face::ALL {
        bc.set(f, Boundary::Periodic);
    }
    bc
}

fn heavy() -> FiberMaterial {
    FiberMaterial {
        linear_density: 5.0,
        radius: 0.01,
        ..Default::default()
    }
}

fn ib() -> CouplingParams {
    CouplingParams {
        method: CouplingMethod::ImmersedBoundary,
        ..Default::default()
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn one_forcing_gives_the_fibers_exactly_the_opposite_of_the_fluid_and_walls() {
    let dims = GridDims::new(16, 16, 16, 1.0 / 16.0);
    let rho = 1000.0f32;
    for (bc, wall_fiber) in [(periodic_all(), false), (DomainBoundaries::closed(), true)] {
        let masks = FaceMasks::build(&CellFlags::all_fluid(dims), &bc);
        let mut vel = MacVelocity::zeros(dims);
        for (a, c) in vel.c.iter_mut().enumerate() {
            for (i, u) in c.iter_mut().enumerate() {
                if masks.fixed[a][i] == 0 {
                    *u = (((i * 13 + a * 5) % 23) as f32 / 23.0 - 0.5) * 0.2;
                }
            }
        }
        fiberflow_core::fluid::boundary::enforce(&mut vel, &masks, &bc);
        let mut fibers = FiberSet::new();
        let a = fibers
            .add_straight([0.2, 0.3, 0.4], [1.0, 0.5, 0.2], 0.5, 9, heavy())
            .unwrap();
        fibers.set_fiber_velocity(a, [0.4, -0.3, 0.2]);
        let b = fibers
            .add_straight([0.7, 0.2, 0.6], [0.0, 1.0, -0.4], 0.4, 5, heavy())
            .unwrap();
        fibers.set_fiber_velocity(b, [-0.2, 0.1, 0.5]);
        if wall_fiber {
            // Along the x_min wall, a third of a cell from it: much of its stencil is fixed.
            let c = fibers
                .add_straight([0.02, 0.2, 0.3], [0.0, 0.3, 1.0], 0.5, 12, heavy())
                .unwrap();
            fibers.set_fiber_velocity(c, [0.3, 0.3, 0.0]);
        }
        let before = vel.clone();
        let mut impulse = vec![[0.0f32; 3]; fibers.pos.len()];
        let mut ws = ImmersedBoundaryWorkspace::default();
        let st = force_with(
            &fibers,
            &mut impulse,
            &mut vel,
            &mut Vec::new(),
            &masks,
            &bc,
            &ib(),
            rho,
            None,
            &mut ws,
        );
        let ex = st.exchanged;
        let cell_mass = (rho * dims.dx.powi(3)) as f64;
        let mut on_particles = [0.0f64; 3];
        for j in &impulse {
            for k in 0..3 {
                on_particles[k] += j[k] as f64;
            }
        }
        let scale = norm(ex.impulse_on_fibers);
        assert!(scale > 0.0 && st.max_slip_after < 0.5 * st.max_slip_before, "{st:?}");
        for k in 0..3 {
            let dp: f64 = vel.c[k]
                .iter()
                .zip(&before.c[k])
                .map(|(x, y)| *x as f64 - *y as f64)
                .sum();
            // A periodic axis stores face 0 twice (as face n): count the copy once.
            let dup = if bc.periodic(k) { dup_sum(&vel, &before, k) } else { 0.0 };
            let fluid = cell_mass * (dp - dup);
            assert!(
                (fluid - ex.impulse_on_fluid[k]).abs() < 1e-6 * scale,
                "component {k}: the faces gained {fluid:e}, reported {:e}",
                ex.impulse_on_fluid[k]
            );
            let sum = ex.impulse_on_fibers[k] + ex.impulse_on_fluid[k] + ex.impulse_on_walls[k];
            assert!(
                sum.abs() < 1e-6 * scale,
                "component {k}: fibers + fluid + walls = {sum:e}"
            );
            assert!(
                (on_particles[k] - ex.impulse_on_fibers[k]).abs() < 1e-6 * scale,
                "component {k}: the particles got {:e}, reported {:e}",
                on_particles[k],
                ex.impulse_on_fibers[k]
            );
        }
        let walls = norm(ex.impulse_on_walls);
        assert_eq!(walls > 1e-3 * scale, wall_fiber, "walls took {walls:e} of {scale:e}");
    }
}

/// Σ over the duplicate faces `n` of periodic component `k` of their change.
fn dup_sum(after: &MacVelocity, before: &MacVelocity, k: usize) -> f64 {
    let d = after.dims;
    let s = d.face_shape(k);
    let mut sum = 0.0;
    for kk in 0..s[2] {
        for jj in 0..s[1] {
            for ii in 0..s[0] {
                if [ii, jj, kk][k] == d.n[k] {
                    let i = d.face(k, ii, jj, kk);
                    sum += after.c[k][i] as f64 - before.c[k][i] as f64;
                }
            }
        }
    }
    sum
}

#[test]
fn thrown_fibers_hand_their_momentum_to_the_fluid_and_the_total_is_kept() {
    let mut p = SimParams::new(GridDims::new(16, 16, 16, 1.0 / 16.0));
    p.boundaries = periodic_all();
    p.fluid.density = 1.0;
    p.fluid.viscosity = 1e-2;
    p.fluid.advection = AdvectionScheme::None;
    p.fluid.pressure.tolerance = 1e-7;
    p.fluid.viscosity_solver.tolerance = 1e-8;
    p.coupling = ib();
    let mut sim = Simulation::new(p).unwrap();
    // 128 ρ·dx² per unit length: heavy enough for the explicit exchange.
    let mat = FiberMaterial {
        linear_density: 0.5,
        ..heavy()
    };
    let fibers = &mut sim.state.fibers;
    let a = fibers
        .add_straight([0.2, 0.3, 0.4], [1.0, 0.5, 0.2], 0.5, 9, mat.clone())
        .unwrap();
    fibers.set_fiber_velocity(a, [0.4, -0.3, 0.2]);
    let b = fibers
        .add_straight([0.6, 0.6, 0.2], [0.0, 0.3, 1.0], 0.4, 7, mat)
        .unwrap();
    fibers.set_fiber_velocity(b, [-0.1, 0.2, 0.5]);
    let p0 = sim.state.fibers.momentum();
    let scale = norm(p0);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        sim.step(0.01).unwrap();
        let c = sim.diagnostics.coupling;
        let jn = norm(c.impulse_on_fibers);
        for k in 0..3 {
            let sum = c.impulse_on_fibers[k] + c.impulse_on_fluid[k] + c.impulse_on_walls[k];
            worst = worst.max(sum.abs() / jn);
        }
    }
    let (fl, fi) = (sim.diagnostics.momentum, sim.state.fibers.momentum());
    let total = [fl[0] + fi[0] - p0[0], fl[1] + fi[1] - p0[1], fl[2] + fi[2] - p0[2]];
    println!(
        "worst per-step imbalance {worst:.2e}; fibers kept {:.3} of their momentum; total drift {:.2e}",
        norm(fi) / scale,
        norm(total) / scale
    );
    assert!(worst < 1e-6, "per-step imbalance {worst:e}");
    assert!(
        norm(fi) < 0.8 * scale,
        "the fibers should hand much of their momentum to the fluid"
    );
    assert!(
        norm(total) < 1e-5 * scale,
        "total momentum drifted by {:e}",
        norm(total) / scale
    );
}
