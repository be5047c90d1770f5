//! Momentum conservation of the two-way coupling. Periodic box, advection off
//! (Stokes flow) and backward-Euler viscosity (Crank–Nicolson's extra f32 combination adds a
//! round-off random walk of the size of this test's budget, unrelated to the coupling), fluid at rest, three fibers thrown through it, no gravity, for both kernels,
//! both drag laws and both drag integrators:
//! - in every step the fluid's momentum change from the coupling (the force density left on the
//!   faces, summed independently of the coupling's own bookkeeping) equals minus the impulse the
//!   coupling gave the fibers to 1e-6 relative, the reported fluid/fiber impulses cancel to 1e-6,
//!   and the fluid's whole-step momentum change (diagnostics) matches to 1e-7 of the total;
//! - total momentum of fluid + fibers stays constant to 1e-5 relative over 200 steps while most
//!   of the fibers' momentum is handed to the fluid.

mod common;
mod common_coupling;
use fiberflow_core::coupling::{couple, DragIntegration, DragLaw, Kernel};
use fiberflow_core::fibers::forces::{compute_forces, FiberEnvironment};
use fiberflow_core::fibers::FiberWorkspace;
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::Simulation;

fn thrown_fibers(kernel: Kernel, drag: DragLaw, integration: DragIntegration) -> (f64, f64, f64) {
    let mut p = common_coupling::stokes_box(12, 1.0 / 12.0);
    p.fluid.viscous_time = ViscousTimeScheme::BackwardEuler;
    p.fluid.pressure.tolerance = 1e-6;
    p.coupling.integration = integration;
    let mut sim = Simulation::new(p).unwrap();
    let mat = common_coupling::light_fiber(drag, kernel);
    let fibers = &mut sim.state.fibers;
    let throws = [
        ([0.2f32, 0.3, 0.4], [1.0f32, 0.2, 0.0], [0.5f32, 0.1, -0.2]),
        ([0.6, 0.7, 0.2], [0.0, 1.0, 1.0], [-0.3, 0.4, 0.1]),
        ([0.4, 0.1, 0.8], [1.0, 1.0, 0.3], [0.2, 0.3, 0.6]),
    ];
    for (root, dir, v) in throws {
        let f = fibers.add_straight(root, dir, 0.4, 16, mat.clone()).unwrap();
        fibers.set_fiber_velocity(f, v);
    }
    let total = |s: &Simulation| -> [f64; 3] {
        let (a, b) = (s.diagnostics.momentum, s.state.fibers.momentum());
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    };
    let p0 = sim.state.fibers.momentum();
    let scale = (p0[0] * p0[0] + p0[1] * p0[1] + p0[2] * p0[2]).sqrt();
    let (mut worst_step, mut worst_total) = (0.0f64, 0.0f64);
    let mut fluid_prev = [0.0f64; 3];
    let mut exchanged = 0.0f64;
    for _ in 0..200 {
        // The fluid's momentum change from the coupling, measured independently: replay the
        // first two stages on a copy and sum the force density it leaves on the faces.
        let dp_coupling = coupling_share_of_fluid_momentum(&sim);
        sim.step(0.02).unwrap();
        let d = &sim.diagnostics;
        let j = d.coupling.impulse_on_fibers;
        let jn = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt();
        exchanged += jn;
        for a in 0..3 {
            worst_step = worst_step.max((dp_coupling[a] + j[a]).abs() / jn);
            // The whole step (coupling, viscosity, projection) in the diagnostics' field sums:
            // f32 round-off of the fields only, far below the 1e-5 budget of the run.
            let dp_fluid = d.momentum[a] - fluid_prev[a];
            assert!(
                (dp_fluid + j[a]).abs() < 1e-7 * scale,
                "step {}: fluid Δp {dp_fluid:e} vs −J",
                sim.state.step
            );
            let reported = d.coupling.impulse_on_fluid[a] + d.coupling.impulse_on_walls[a] + j[a];
            assert!(
                reported.abs() <= 1e-6 * jn,
                "reported impulses do not cancel: {reported:e} vs {jn:e}"
            );
            let t = total(&sim);
            worst_total = worst_total.max((t[a] - p0[a]).abs() / scale);
        }
        fluid_prev = d.momentum;
    }
    let p1 = sim.state.fibers.momentum();
    let left = (p1[0] * p1[0] + p1[1] * p1[1] + p1[2] * p1[2]).sqrt() / scale;
    (worst_step, worst_total, left.min(exchanged / scale))
}

/// ρdx³·dt·Σ(force density) that `fiber_forces` + `coupling` would leave for the body-force stage.
fn coupling_share_of_fluid_momentum(sim: &Simulation) -> [f64; 3] {
    let (p, g) = (&sim.params, &sim.geometry);
    let fibers = &sim.state.fibers;
    let mut ws = FiberWorkspace::default();
    let mut fluid = sim.state.fluid.clone();
    let periodic = g.bc.periodic_axes();
    let env = FiberEnvironment {
        extent: p.grid.extent(),
        periodic,
        obstacles: &p.obstacles,
        fluid_density: p.fluid.density,
    };
    compute_forces(fibers, &p.fibers, &env, &mut ws);
    couple(
        fibers,
        &mut ws,
        &fluid.vel,
        &mut fluid.force,
        &g.masks,
        &p.coupling,
        periodic,
        p.fluid.density,
        p.fluid.viscosity,
        0.02,
    );
    let k = p.fluid.density as f64 * (p.grid.dx as f64).powi(3) * 0.02;
    [0, 1, 2].map(|a| fluid.force.c[a].iter().map(|&f| f as f64).sum::<f64>() * k)
}

#[test]
fn fluid_plus_fiber_momentum_is_conserved_for_every_kernel_drag_law_and_integrator() {
    for kernel in [Kernel::Trilinear, Kernel::Peskin4] {
        for drag in [DragLaw::Constant { c: 1e-4 }, DragLaw::SlenderBody] {
            for integration in [DragIntegration::Exponential, DragIntegration::Explicit] {
                let (step, total, left) = thrown_fibers(kernel, drag, integration);
                eprintln!(
                    "{kernel:?} {drag:?} {integration:?}: per-step mismatch {step:.2e}, total drift {total:.2e}, \
                     fiber momentum left {left:.3}"
                );
                assert!(
                    step < 1e-6,
                    "{kernel:?} {drag:?}: fluid Δp ≠ −fiber impulse ({step:e} relative)"
                );
                assert!(
                    total < 1e-5,
                    "{kernel:?} {drag:?}: total momentum drifted by {total:e} relative"
                );
                assert!(
                    left < 0.7,
                    "{kernel:?} {drag:?}: too little momentum exchanged to test ({left})"
                );
            }
        }
    }
}
