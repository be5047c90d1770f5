use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::{Boundary, DomainBoundaries, Face, GridDims};
use fiberflow_core::{SimParams, Simulation};
use rand::{Rng, SeedableRng};
fn main() {
    let per: bool = std::env::args().nth(1).unwrap() == "p";
    let n = 16;
    let mut p = SimParams::new(GridDims::new(n, n, 2, 0.1));
    if per { let mut bc = DomainBoundaries::closed(); for f in Face::ALL { bc.set(f, Boundary::Periodic); } p.boundaries = bc; }
    p.fluid.density = 1.0; p.fluid.viscosity = 0.0; p.fluid.advection = AdvectionScheme::None; p.fluid.pressure.tolerance = 1e-8;
    let mut sim = Simulation::new(p).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for a in 0..3 { for u in sim.state.fluid.vel.c[a].iter_mut() { *u = rng.gen_range(-1.0..1.0); } }
    fiberflow_core::fluid::boundary::enforce(&mut sim.state.fluid.vel, &sim.geometry.masks, &sim.geometry.bc);
    let e = |s: &Simulation| -> f64 { s.state.fluid.vel.c.iter().map(|c| c.iter().map(|x| (*x as f64).powi(2)).sum::<f64>()).sum() };
    let e0 = e(&sim);
    let d = sim.step(0.01).unwrap().clone();
    println!("before {e0:.4} after {:.4} div {:.3e} its {}", e(&sim), d.max_divergence, d.pressure.iterations);
    let e1 = e(&sim);
    let d = sim.step(0.01).unwrap().clone();
    println!("again {e1:.4} after {:.4} div {:.3e} its {}", e(&sim), d.max_divergence, d.pressure.iterations);
}
