//! Momentum conservation of the flux-form advection (`AdvectionScheme::Conservative`): a periodic
//! box of fluid with a Taylor–Green vortex (zero net momentum) and a free fiber thrown through
//! it, exchanging momentum through the two-way coupling, 500 steps. The total momentum of
//! fluid + fiber must stay constant to 1e-6 of its initial value while the fiber hands over 20%
//! of its momentum to the fluid. The semi-Lagrangian default run on the same case must drift by far
//! more, or the check would not test the advection. Backward-Euler viscosity with tight solver
//! tolerances, as in `coupling_momentum.rs`: Crank–Nicolson's extra f32 combinations per step add
//! a round-off random walk of ~4e-6 here, unrelated to the advection.
use fiberflow_core::fibers::FiberMaterial;
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::fluid::summary::summarize;
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::{Boundary, Face, GridDims};
use fiberflow_core::{SimParams, Simulation};

/// (largest relative drift of the total momentum, fraction of the fiber's momentum left).
fn vortex_and_thrown_fiber(scheme: AdvectionScheme) -> (f64, f64) {
    let n = 16;
    let mut p = SimParams::new(GridDims::new(n, n, n, 1.0 / n as f32));
    for f in Face::ALL {
        p.boundaries.set(f, Boundary::Periodic);
    }
    p.fluid.density = 1.0;
    p.fluid.viscosity = 5e-3;
    p.fluid.advection = scheme;
    p.fluid.viscous_time = ViscousTimeScheme::BackwardEuler;
    p.fluid.viscosity_solver.tolerance = 1e-9;
    p.fluid.pressure.tolerance = 1e-7;
    let mut sim = Simulation::new(p).unwrap();
    let tau = std::f32::consts::TAU;
    sim.state.fluid.vel.fill_with(|a, x| match a {
        0 => 0.2 * (tau * x[0]).sin() * (tau * x[1]).cos(),
        1 => -0.2 * (tau * x[0]).cos() * (tau * x[1]).sin(),
        _ => 0.0,
    });
    let mat = FiberMaterial {
        linear_density: 0.1,
        radius: 5e-3,
        bending_stiffness: 1e-5,
        ..Default::default()
    };
    let fibers = &mut sim.state.fibers;
    let f = fibers
        .add_straight([0.2, 0.3, 0.4], [1.0, 0.3, 0.2], 0.5, 16, mat)
        .unwrap();
    fibers.set_fiber_velocity(f, [0.8, 0.2, -0.4]);
    let total = |s: &Simulation, fluid: [f64; 3]| -> [f64; 3] {
        let b = s.state.fibers.momentum();
        [fluid[0] + b[0], fluid[1] + b[1], fluid[2] + b[2]]
    };
    let (flags, periodic) = (&sim.geometry.flags, sim.geometry.bc.periodic_axes());
    let fluid0 = summarize(&sim.state.fluid.vel, flags, periodic, 1.0).momentum;
    let p0 = total(&sim, fluid0);
    let b0 = sim.state.fibers.momentum();
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let scale = norm(p0);
    let mut drift = 0.0f64;
    for _ in 0..500 {
        sim.step(0.01).unwrap();
        let t = total(&sim, sim.diagnostics.momentum);
        drift = drift.max(norm([t[0] - p0[0], t[1] - p0[1], t[2] - p0[2]]) / scale);
    }
    let left = norm(sim.state.fibers.momentum()) / norm(b0);
    println!("{scheme:?}: total momentum drift {drift:.2e} relative, fiber momentum left {left:.3}");
    (drift, left)
}

#[test]
fn flux_form_advection_conserves_fluid_plus_fiber_momentum_to_1e_6() {
    let (drift, left) = vortex_and_thrown_fiber(AdvectionScheme::Conservative);
    assert!(drift < 1e-6, "total momentum drifted by {drift:e} relative");
    assert!(
        left < 0.8,
        "the fiber kept {left:.3} of its momentum: too little was exchanged"
    );
    let (sl, _) = vortex_and_thrown_fiber(AdvectionScheme::default());
    assert!(
        sl > 100.0 * drift,
        "semi-Lagrangian drift {sl:e} vs conservative {drift:e}"
    );
}
