//! What a run holds at its peak, for comparing the scene's memory estimate with a measured peak:
//! a lid-driven box of `N³` cells with a grid of strands and tracers is built, constructed as the
//! Python `Simulation` does (the built fibers copied in, tracers seeded, the initial state kept
//! for `reset`), stepped once and checkpointed (the encoded bytes and the copy handed to the
//! writer alive together). Prints the estimate and the heap bytes the run accounts for; run under
//! `/usr/bin/time -v` for the peak resident set:
//!
//! `cargo build --release -p fiberflow-scene --example peak_memory &&
//!  /usr/bin/time -v target/release/examples/peak_memory 128 [strands per side, default 32] [tracers, default 100000]`

use fiberflow_core::Simulation;

/// The scene used: `n³` cells, `strands²` strands of 32 particles, `tracers` tracers.
fn scene(n: usize, strands: usize, tracers: usize) -> String {
    format!(
        "[domain]\nsize = [0.1, 0.1, 0.1]\nresolution = [{n}, {n}, {n}]\n\
         [boundaries]\ny_max = {{ type = \"moving_wall\", velocity = [0.1, 0.0, 0.0] }}\n\
         [[fibers]]\ntype = \"grid\"\nroot_min = [0.02, 0.0, 0.02]\nroot_max = [0.08, 0.0, 0.08]\n\
         count = [{strands}, {strands}]\ndirection = [0.0, 1.0, 0.0]\nlength = 0.05\nparticles = 32\n\
         [tracers]\ncount = {tracers}\n[time]\ndt = 0.005\nend = 1.0\n"
    )
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(64);
    let arg = |i: usize, d: usize| std::env::args().nth(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let text = scene(n, arg(2, 32), arg(3, 100_000));
    let (_, built) = fiberflow_scene::load_toml(&text, "peak.toml").unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(built.params.clone()).expect("valid parameters");
    sim.state.fibers = built.fiber_set.clone();
    sim.seed_tracers();
    let initial = sim.state.clone();
    sim.step(built.dt as f32).expect("one step");
    let bytes = postcard::to_allocvec(&(&sim.params, &sim.state)).expect("checkpoint encodes");
    let handed = bytes.clone();
    println!(
        "{n}³: estimate {:.1} MiB; fluid state + geometry + workspace {:.1} MiB, checkpoint {:.1} MiB ×2, \
         {} particles, {} tracers",
        built.memory_bytes as f64 / 1048576.0,
        sim.fluid_bytes() as f64 / 1048576.0,
        handed.len() as f64 / 1048576.0,
        built.particles(),
        initial.tracers.pos.len(),
    );
}
