//! The memory estimate of a scene is within 20% of the peak resident set of a run of it: a 64³
//! box with 32 768 fiber particles and 10⁵ tracers, constructed as the Python `Simulation` does
//! (fibers copied in, tracers seeded, the initial state kept for `reset`), stepped once and
//! checkpointed with the encoded bytes and their copy alive together. Alone in its test binary so
//! that the process's high-water mark is this run's (Linux: `VmHWM` of `/proc/self/status`).

use fiberflow_core::Simulation;

fn peak_resident_bytes() -> Option<usize> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: usize = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}

#[test]
fn the_memory_estimate_is_within_20_percent_of_the_peak_resident_set() {
    let text = "[domain]\nsize = [0.1, 0.1, 0.1]\nresolution = [64, 64, 64]\n\
        [boundaries]\ny_max = { type = \"moving_wall\", velocity = [0.1, 0.0, 0.0] }\n\
        [[fibers]]\ntype = \"grid\"\nroot_min = [0.02, 0.0, 0.02]\nroot_max = [0.08, 0.0, 0.08]\n\
        count = [32, 32]\ndirection = [0.0, 1.0, 0.0]\nlength = 0.05\nparticles = 32\n\
        [tracers]\ncount = 100000\n[time]\ndt = 0.005\nend = 1.0\n";
    let (_, built) = fiberflow_scene::load_toml(text, "peak.toml").unwrap();
    let mut sim = Simulation::new(built.params.clone()).unwrap();
    sim.state.fibers = built.fiber_set.clone();
    sim.seed_tracers();
    let initial = sim.state.clone();
    sim.step(built.dt as f32).unwrap();
    let bytes = postcard::to_allocvec(&(&sim.params, &sim.state)).unwrap();
    let handed = bytes.clone();
    let Some(peak) = peak_resident_bytes() else {
        eprintln!("no /proc/self/status: peak not measurable here");
        return;
    };
    // Everything counted is still alive at the measurement.
    std::hint::black_box((&initial, &bytes, &handed));
    let ratio = built.memory_bytes as f64 / peak as f64;
    assert!(
        (0.8..=1.2).contains(&ratio),
        "estimate {} B, peak {peak} B (ratio {ratio:.2})",
        built.memory_bytes
    );
}
