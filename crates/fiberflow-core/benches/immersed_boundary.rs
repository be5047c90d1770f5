//! Immersed-boundary benchmark: a quasi-2D channel (inflow, outflow, free-slip sides, periodic
//! and four cells thick along z) at Re = 100 on the diameter D = 24 cells, 10 D × 6.7 D, with a
//! pinned circle of fibers across it (one per z layer, each an open fiber whose ends meet within
//! a cell). Prints the forcing's cost per Lagrangian point and per conjugate-gradient iteration
//! (the stage at 11 iterations against 1), and the median step with the circle against the same
//! channel without it, with both pressure stages (the bare channel's uniform stream needs no
//! pressure iterations, so the difference is mostly the wake's pressure solve, not the forcing).
//!
//! Run: `cargo bench -p fiberflow-core --bench immersed_boundary`.
use fiberflow_core::coupling::CouplingMethod;
use fiberflow_core::fibers::FiberMaterial;
use fiberflow_core::grid::{Boundary, Face, GridDims, InflowProfile};
use fiberflow_core::{SimParams, Simulation};
use std::time::Instant;

const D: usize = 24;

fn channel(with_circle: bool, iterations: usize) -> Simulation {
    let dx = 1.0 / D as f32;
    let mut p = SimParams::new(GridDims::new(10 * D, 160, 4, dx));
    let inflow = Boundary::Inflow {
        speed: 1.0,
        profile: InflowProfile::Uniform,
    };
    p.boundaries.set(Face::XMin, inflow);
    p.boundaries.set(Face::XMax, Boundary::Outflow);
    for f in [Face::YMin, Face::YMax] {
        p.boundaries.set(f, Boundary::FreeSlip);
    }
    for f in [Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::Periodic);
    }
    p.fluid.density = 1.0;
    p.fluid.viscosity = 1.0 / 100.0;
    p.coupling.method = CouplingMethod::ImmersedBoundary;
    p.coupling.immersed_boundary.iterations = iterations;
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.c[0].iter_mut().for_each(|u| *u = 1.0);
    if with_circle {
        let n = 76; // ~one cell apart on the circumference π·24 cells
        for k in 0..4 {
            let z = (k as f32 + 0.5) * dx;
            let pts: Vec<[f32; 3]> = (0..n)
                .map(|q| {
                    let a = std::f32::consts::TAU * q as f32 / n as f32;
                    [2.5 + 0.5 * a.cos(), 80.0 * dx + 0.5 * a.sin(), z]
                })
                .collect();
            let f = sim.state.fibers.add_fiber(&pts, FiberMaterial::default()).unwrap();
            for q in 0..n {
                sim.state.fibers.pin(f, q).unwrap();
            }
        }
    }
    sim
}

fn median_step_ms(sim: &mut Simulation, stage: &str, steps: usize) -> (f64, f64) {
    let dt = 0.4 / D as f32;
    for _ in 0..20 {
        sim.step(dt).unwrap();
    }
    let (mut step, mut st) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        let t0 = Instant::now();
        sim.step(dt).unwrap();
        step.push(t0.elapsed().as_secs_f64() * 1e3);
        st.push(sim.timers.get(stage) * 1e3);
    }
    let med = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v[v.len() / 2]
    };
    (med(step), med(st))
}

fn main() {
    let steps = 30;
    let (bare, bare_pressure) = median_step_ms(&mut channel(false, 3), "pressure", steps);
    let mut with = channel(true, 3);
    let (full, forcing) = median_step_ms(&mut with, "immersed_boundary", steps);
    let (_, pressure) = median_step_ms(&mut with, "pressure", steps);
    let points = with.diagnostics.immersed_boundary.points;
    let (_, one) = median_step_ms(&mut channel(true, 1), "immersed_boundary", steps);
    let (_, eleven) = median_step_ms(&mut channel(true, 11), "immersed_boundary", steps);
    let cells = with.params.grid.cells();
    println!("channel {cells} cells, circle of {points} Lagrangian points (D = {D} cells)");
    println!(
        "forcing: {forcing:.3} ms per step at 3 iterations; {:.3} µs per point per iteration (11 against 1)",
        (eleven - one) * 1e3 / 10.0 / points as f64
    );
    println!(
        "step: {full:.2} ms with the circle, {bare:.2} ms without (+{:.1}%); of which pressure {pressure:.2} and {bare_pressure:.2} ms (a uniform stream has nothing to project)",
        100.0 * (full / bare - 1.0)
    );
}
