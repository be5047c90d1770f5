//! What fiber contact adds to a gallery scene's step: the scene (default `hair-in-current`) is
//! stepped with `[contact]` off and on (the same scene otherwise; tracers seeded as the Python
//! `Simulation` does), and the median wall time per step of each printed with their ratio and the
//! contact stage's own median.
//!
//! `cargo run --release -p fiberflow-scene --example contact_overhead [scene] [steps, default 20]`

use fiberflow_core::tracers::{TracerDomain, TracerSet};
use fiberflow_core::Simulation;
use std::time::Instant;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    xs[xs.len() / 2]
}

/// Median seconds per step and the median of the contact stage alone.
fn run(name: &str, contact: bool, steps: usize) -> (f64, f64) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let (_, built) = fiberflow_scene::load_toml(&text, name).unwrap_or_else(|e| panic!("{e}"));
    let mut params = built.params.clone();
    params.fibers.contact.enabled = contact;
    let mut sim = Simulation::new(params).expect("valid parameters");
    sim.state.fibers = built.fiber_set.clone();
    let tp = &sim.params.tracers;
    let dom = TracerDomain {
        flags: &sim.geometry.flags,
        bc: &sim.geometry.bc,
    };
    sim.state.tracers = TracerSet::seeded(tp.count, tp.seed, &tp.source, &dom);
    let dt = built.dt as f32;
    let (mut total, mut stage) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        let t0 = Instant::now();
        sim.step(dt).unwrap();
        total.push(t0.elapsed().as_secs_f64());
        stage.push(sim.timers.get("contact"));
    }
    (median(total), median(stage))
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "hair-in-current".into());
    let steps = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(20);
    let (off, _) = run(&name, false, steps);
    let (on, stage) = run(&name, true, steps);
    println!(
        "{name}: {:.2} ms/step without contact, {:.2} ms with (contact stage {:.2} ms): +{:.1}%",
        off * 1e3,
        on * 1e3,
        stage * 1e3,
        100.0 * (on / off - 1.0)
    );
}
