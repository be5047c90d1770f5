use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::{Boundary, DomainBoundaries, Face, GridDims};
use fiberflow_core::{SimParams, Simulation};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args[1].parse().unwrap();
    let scheme = match args[2].as_str() { "sl" => AdvectionScheme::SemiLagrangian, "mc" => AdvectionScheme::MacCormack, "none" => AdvectionScheme::None, _ => AdvectionScheme::Bfecc };
    let nu: f32 = args[3].parse().unwrap();
    let two_pi = std::f32::consts::TAU;
    let dx = two_pi / n as f32;
    let mut p = SimParams::new(GridDims::new(n, n, 2, dx));
    let mut bc = DomainBoundaries::closed();
    for f in Face::ALL { bc.set(f, Boundary::Periodic); }
    p.boundaries = bc;
    p.fluid.density = 1.0; p.fluid.viscosity = nu; p.fluid.advection = scheme; p.fluid.pressure.tolerance = 1e-8;
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.fill_with(|a, x| match a { 0 => x[0].sin() * x[1].cos(), 1 => -x[0].cos() * x[1].sin(), _ => 0.0 });
    sim.step(1e-9).unwrap();
    let e0 = sim.diagnostics.kinetic_energy;
    println!("e0 {e0} expected {}", 0.25 * (two_pi as f64).powi(2) * 2.0 * dx as f64);
    let mult: usize = std::env::args().nth(4).map(|s| s.parse().unwrap()).unwrap_or(1); let steps = n / 2 * mult; let dt = 1.0 / steps as f32;
    for _ in 0..steps {
        let d = sim.step(dt).unwrap().clone();
        println!("t {:.3} ke/e0 {:.5} exact {:.5} div {:.2e} pits {} visc {}", sim.state.time, d.kinetic_energy / e0, (-4.0 * nu as f64 * sim.state.time).exp(), d.max_divergence, d.pressure.iterations, d.viscosity_iterations);
    }
}
