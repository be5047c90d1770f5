//! Runs the default demo scene (a smoke-plume-like current around an obstacle) and prints its
//! diagnostics every few steps.
use fiberflow_core::scenes::{smoke_plume, smoke_plume_dt};
use fiberflow_core::Simulation;

fn main() {
    let n = 32;
    let mut sim = Simulation::new(smoke_plume(n)).expect("demo scene is valid");
    let dt = smoke_plume_dt(n);
    println!("fiberflow demo: smoke plume {n}³, dt = {dt:.4} s");
    println!(
        "{:>5} {:>8} {:>12} {:>12} {:>6} {:>6} {:>8}",
        "step", "t (s)", "KE (J)", "max|div|", "CFL", "p-its", "ms/step"
    );
    for s in 1..=40 {
        let t0 = std::time::Instant::now();
        let d = match sim.step(dt) {
            Ok(d) => d.clone(),
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        };
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        if s % 5 == 0 {
            println!(
                "{s:>5} {:>8.3} {:>12.4e} {:>12.3e} {:>6.2} {:>6} {:>8.2}",
                sim.state.time, d.kinetic_energy, d.max_divergence, d.cfl, d.pressure.iterations, ms
            );
        }
    }
    println!("stage times of the last step (ms):");
    for (name, s) in &sim.timers.last {
        println!("  {name:<16} {:>8.3}", s * 1e3);
    }
}
