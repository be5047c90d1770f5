//! Drag relaxation of fibers whose particles crowd the cells (about two per cell): a 24³
//! periodic box of fluid at rest (ρ = 1 kg/m³), one free fiber of 21 particles over 10 cells
//! thrown at 0.04 m/s, dt = 0.02 s, for the constant law at c = 0.05 and 5 kg/s and the cylinder
//! law, in Stokes flow (advection off).
//! - With each particle relaxing against its faces' fluid as if alone, the fluid's response to the
//!   neighbours' impulses is missed: at c = 0.05 kg/s the relative velocity overshoots (changes
//!   sign) within a single coupling step.
//! - With the face fluid mass shared among the particles on it: the thrown fiber's particles all
//!   keep the direction of their relative velocity through the coupling step (w⁺·w ≥ 0,
//!   |w⁺| ≤ |w|); over 100 whole steps the exchanged impulse never reverses (the fiber's impulse
//!   always opposes its initial momentum), the fluid never gets faster than the fiber was thrown,
//!   and fluid + fiber momentum is conserved to 1e-6 of the initial momentum per step.

mod common;
mod common_coupling;
use fiberflow_core::coupling::{couple, interpolate, DragLaw, Kernel};
use fiberflow_core::fibers::added_mass::momentum_with_added_mass;
use fiberflow_core::fibers::forces::{compute_forces, FiberEnvironment};
use fiberflow_core::fibers::FiberWorkspace;
use fiberflow_core::Simulation;

const DT: f32 = 0.02;
const V0: f32 = 0.04;

fn dense_fiber(drag: DragLaw, shared: bool, kernel: Kernel) -> Simulation {
    let n = 24;
    let dx = 1.0 / n as f32;
    let mut p = common_coupling::stokes_box(n, dx);
    p.fluid.pressure.tolerance = 1e-7;
    p.coupling.shared_fluid_mass = shared;
    let mut sim = Simulation::new(p).unwrap();
    let mat = common_coupling::light_fiber(drag, kernel);
    let fibers = &mut sim.state.fibers;
    let f = fibers
        .add_straight([0.3, 0.45, 0.5], [1.0, 0.1, 0.05], 10.0 * dx, 21, mat)
        .unwrap();
    fibers.set_fiber_velocity(f, [0.6 * V0, 0.0, 0.8 * V0]);
    sim
}

/// One coupling stage replayed on copies: the smallest `w⁺·w/|w|²` and largest `|w⁺|/|w|` over
/// the particles, `w` the relative velocity before it and `w⁺` after both sides took their
/// impulses.
fn relaxation_within_a_step(sim: &Simulation) -> (f32, f32) {
    let (p, g) = (&sim.params, &sim.geometry);
    let mut fibers = sim.state.fibers.clone();
    let mut fluid = sim.state.fluid.clone();
    let periodic = g.bc.periodic_axes();
    let env = FiberEnvironment {
        extent: p.grid.extent(),
        periodic,
        obstacles: &p.obstacles,
        fluid_density: p.fluid.density,
    };
    let mut ws = FiberWorkspace::default();
    compute_forces(&fibers, &p.fibers, &env, &mut ws);
    let rel = |vel: &fiberflow_core::grid::MacVelocity, v: &[[f32; 3]], pos: &[[f32; 3]], k: Kernel| -> Vec<[f32; 3]> {
        pos.iter()
            .zip(v)
            .map(|(x, v)| {
                let (u, _) = interpolate(vel, k, *x, periodic);
                [u[0] - v[0], u[1] - v[1], u[2] - v[2]]
            })
            .collect()
    };
    let kernel = fibers.materials[0].kernel;
    let before = rel(&fluid.vel, &fibers.vel, &fibers.pos, kernel);
    couple(
        &fibers,
        &mut ws,
        &fluid.vel,
        &mut fluid.force,
        &g.masks,
        &p.coupling,
        periodic,
        p.fluid.density,
        p.fluid.viscosity,
        DT,
    );
    for (i, v) in fibers.vel.iter_mut().enumerate() {
        for a in 0..3 {
            v[a] += ws.impulse[i][a] / fibers.mass[i];
        }
    }
    for a in 0..3 {
        for (u, f) in fluid.vel.c[a].iter_mut().zip(&fluid.force.c[a]) {
            *u += DT * f;
        }
    }
    let after = rel(&fluid.vel, &fibers.vel, &fibers.pos, kernel);
    let (mut min_dot, mut max_ratio) = (f32::INFINITY, 0.0f32);
    for (w, w1) in before.iter().zip(&after) {
        let ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        if ww < 1e-12 {
            continue;
        }
        min_dot = min_dot.min((w[0] * w1[0] + w[1] * w1[1] + w[2] * w1[2]) / ww);
        max_ratio = max_ratio.max(((w1[0] * w1[0] + w1[1] * w1[1] + w1[2] * w1[2]) / ww).sqrt());
    }
    (min_dot, max_ratio)
}

fn total_momentum(sim: &Simulation) -> [f64; 3] {
    let (a, b) = (sim.diagnostics.momentum, sim.diagnostics.fiber_momentum);
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[test]
fn per_particle_relaxation_overshoots_when_particles_share_cells() {
    let sim = dense_fiber(DragLaw::Constant { c: 0.05 }, false, Kernel::Trilinear);
    let (min_dot, max_ratio) = relaxation_within_a_step(&sim);
    eprintln!("per particle, c = 0.05 kg/s: min w⁺·w/|w|² = {min_dot:.3}, max |w⁺|/|w| = {max_ratio:.3}");
    assert!(
        min_dot < 0.0,
        "the per-particle relaxation did not overshoot ({min_dot})"
    );
}

#[test]
fn shared_fluid_mass_relaxes_monotonically_and_conserves_momentum_with_two_particles_per_cell() {
    let laws = [
        DragLaw::Constant { c: 0.05 },
        DragLaw::Constant { c: 5.0 },
        DragLaw::Cylinder {
            normal_cd: None,
            tangential_cd: None,
        },
    ];
    for kernel in [Kernel::Trilinear, Kernel::Peskin4] {
        for drag in laws {
            let mut sim = dense_fiber(drag, true, kernel);
            let p0 = sim.state.fibers.momentum();
            let scale = (p0[0] * p0[0] + p0[1] * p0[1] + p0[2] * p0[2]).sqrt();
            let (min_dot, max_ratio) = relaxation_within_a_step(&sim);
            let (mut min_impulse, mut max_u, mut worst) = (f64::INFINITY, 0.0f32, 0.0f64);
            // Fiber and the fluid it carries (the cylinder law's added mass), fluid at rest.
            let mut prev = momentum_with_added_mass(&sim.state.fibers, sim.params.fluid.density);
            for _ in 0..100 {
                sim.step(DT).unwrap();
                let j = sim.diagnostics.coupling.impulse_on_fibers;
                // The impulse along the thrown direction, relative to the initial momentum: ≤ 0.
                min_impulse = min_impulse.min(-(j[0] * p0[0] + j[1] * p0[1] + j[2] * p0[2]) / (scale * scale));
                max_u = max_u.max(sim.state.fluid.vel.max_abs());
                let t = total_momentum(&sim);
                for a in 0..3 {
                    worst = worst.max((t[a] - prev[a]).abs() / scale);
                }
                prev = t;
            }
            let v_left = sim.state.fibers.momentum();
            let left = (v_left[0].powi(2) + v_left[1].powi(2) + v_left[2].powi(2)).sqrt() / scale;
            eprintln!(
                "{kernel:?} {drag:?}: first step min w⁺·w/|w|² {min_dot:.3}, max |w⁺|/|w| {max_ratio:.4}; \
                 min −J·p₀/|p₀|² {min_impulse:.2e}, max |u| {max_u:.4} m/s, momentum step error {worst:.1e}, \
                 fiber momentum left {left:.3}"
            );
            assert!(
                min_dot >= 0.0,
                "{kernel:?} {drag:?}: the relative velocity changed sign ({min_dot})"
            );
            assert!(
                max_ratio <= 1.0 + 1e-4,
                "{kernel:?} {drag:?}: |w| grew in a step ({max_ratio})"
            );
            assert!(
                min_impulse >= 0.0,
                "{kernel:?} {drag:?}: the exchanged impulse reversed ({min_impulse:e})"
            );
            assert!(
                max_u <= V0,
                "{kernel:?} {drag:?}: fluid faster than the thrown fiber ({max_u})"
            );
            assert!(
                worst < 1e-6,
                "{kernel:?} {drag:?}: momentum changed by {worst:e} in a step"
            );
            assert!(
                left < 0.9,
                "{kernel:?} {drag:?}: too little momentum exchanged to test ({left})"
            );
        }
    }
}
