//! Immersed-boundary benchmark on the `cylinder-wake` gallery scene's fluid (built here as the
//! scene builds it, tracers left out): a quasi-2D channel 240 × 120 × 2 cells (dx = 1 mm; inflow
//! 1 cm/s, outflow, free-slip sides, periodic along z), water at Re = 100 on the 12 mm cylinder,
//! a pinned ring of 36 particles (a closed fiber), dt = 25 ms. Prints:
//! - the forcing's cost per Lagrangian point and per conjugate-gradient iteration (the stage at
//!   11 iterations against 1, on the same flow);
//! - the median step with the ring against the same grid and flow without it: after a start-up
//!   that grows the wake, steps alternate with and without the ring (taken out for one step and
//!   put back, its last corrections kept), so both see the same wake and the same pressure work;
//! - the same against the bare channel (a uniform stream: no pressure iterations at all).
//!
//! Run: `cargo bench -p fiberflow-core --bench immersed_boundary` (`-- 200` sets the start-up
//! steps, default 400).
#[path = "../tests/common/channel.rs"]
mod channel;

use channel::channel_params;
use fiberflow_core::fibers::{FiberMaterial, FiberSet};
use fiberflow_core::grid::GridDims;
use fiberflow_core::Simulation;
use std::time::Instant;

const DT: f32 = 0.025;

fn channel(with_ring: bool, iterations: usize) -> Simulation {
    let mut p = channel_params(GridDims::new(240, 120, 2, 1e-3), 0.01, 1000.0, 1.2e-6);
    p.coupling.immersed_boundary.iterations = iterations;
    let mut sim = Simulation::new(p).unwrap();
    if with_ring {
        let n = 36;
        let pts: Vec<[f32; 3]> = (0..n)
            .map(|q| {
                let a = std::f32::consts::TAU * q as f32 / n as f32;
                [0.06 + 0.0057 * a.cos(), 0.0595 + 0.0057 * a.sin(), 0.001]
            })
            .collect();
        let fibers = &mut sim.state.fibers;
        let f = fibers.add_closed_fiber(&pts, FiberMaterial::default()).unwrap();
        for q in 0..n {
            fibers.pin(f, q).unwrap();
        }
    }
    sim
}

fn med(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// `steps` timed steps of `sim`: the step (ms) and the stage `stage` (ms), medians.
fn timed(sim: &mut Simulation, stage: &str, steps: usize) -> (f64, f64) {
    let (mut step, mut st) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        let t0 = Instant::now();
        sim.step(DT).unwrap();
        step.push(t0.elapsed().as_secs_f64() * 1e3);
        st.push(sim.timers.get(stage) * 1e3);
    }
    (med(step), med(st))
}

fn main() {
    let warm: usize = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(400);
    let steps = 40;
    let mut with = channel(true, 3);
    for _ in 0..warm {
        with.step(DT).unwrap();
    }
    let points = with.diagnostics.immersed_boundary.points;
    // Alternate: a step with the ring, a step without it, on the same developing wake.
    let ring = with.state.fibers.clone();
    let (mut on, mut off, mut forcing) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..steps {
        with.state.fibers = ring.clone();
        let (t, f) = timed(&mut with, "immersed_boundary", 1);
        on.push(t);
        forcing.push(f);
        with.state.fibers = FiberSet::new();
        off.push(timed(&mut with, "immersed_boundary", 1).0);
    }
    let (on, off, forcing) = (med(on), med(off), med(forcing));
    // The stage alone at 1 and 11 iterations allowed on the same flow, with the iterations the
    // warm-started solve actually ran (it stops early once the slip is at round-off).
    let mut per_iteration = |it: usize| {
        with.state.fibers = ring.clone();
        with.params.coupling.immersed_boundary.iterations = it;
        let ms = timed(&mut with, "immersed_boundary", steps).1;
        (ms, with.diagnostics.immersed_boundary.iterations.max(1))
    };
    let ((one, _), (eleven, ran)) = (per_iteration(1), per_iteration(11));
    let (bare, _) = timed(&mut channel(false, 3), "pressure", steps);
    let cells = with.params.grid.cells();
    println!("cylinder-wake fluid: {cells} cells, ring of {points} Lagrangian points, {warm} start-up steps");
    println!(
        "forcing: {forcing:.3} ms per step at 3 iterations; at most {:.3} µs per point per iteration (the stage over the points and the {ran} iterations run of 11 allowed: {eleven:.3} ms; 1 allowed: {one:.3} ms)",
        eleven * 1e3 / (ran * points) as f64
    );
    println!(
        "step: {on:.2} ms with the ring, {off:.2} ms without it on the same wake ({:.3}×); the bare uniform channel {bare:.2} ms ({:.3}×)",
        on / off,
        on / bare
    );
}
