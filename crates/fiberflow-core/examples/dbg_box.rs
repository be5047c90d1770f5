use fiberflow_core::fluid::{AdvectionScheme, Splitting};
use fiberflow_core::grid::GridDims;
use fiberflow_core::{SimParams, Simulation};
use rand::{Rng, SeedableRng};
fn main() {
    let n = 16;
    let mut p = SimParams::new(GridDims::new(n, n, n, 1.0 / n as f32));
    p.fluid.density = 1.0; p.fluid.viscosity = 1e-3; p.fluid.advection = AdvectionScheme::SemiLagrangian; p.fluid.pressure.tolerance = 1e-8;
    if std::env::args().nth(1).as_deref() == Some("chorin") { p.fluid.splitting = Splitting::Chorin; }
    let mut sim = Simulation::new(p).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for a in 0..3 { for u in sim.state.fluid.vel.c[a].iter_mut() { *u = rng.gen_range(-1.0..1.0); } }
    for (i, dt) in [1e-6f32, 0.03, 0.03, 0.03, 0.03, 0.03].iter().enumerate() {
        let d = sim.step(*dt).unwrap().clone();
        let pmax = sim.state.fluid.pressure.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        println!("{i} ke {:.4e} div {:.2e} its {} res {:.2e} conv {} pmax {pmax:.3e}", d.kinetic_energy, d.max_divergence, d.pressure.iterations, d.pressure.residual, d.pressure.converged);
    }
}
