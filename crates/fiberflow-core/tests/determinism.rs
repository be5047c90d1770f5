//! The same run with 1 and 2 rayon threads gives bitwise-identical velocity and pressure
//! (inflow, outflow, an obstacle, MacCormack advection, viscosity, MGPCG).
use fiberflow_core::fluid::{AdvectionScheme, PressureSolver};
use fiberflow_core::scenes::smoke_plume;
use fiberflow_core::Simulation;

fn run(threads: usize, solver: PressureSolver) -> (Vec<[Vec<f32>; 3]>, Vec<f32>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        // The benchmark's smoke plume (inflow, outflow, an obstacle, body force) at 20³.
        let mut p = smoke_plume(20);
        p.fluid.viscosity = 1e-3;
        p.fluid.advection = AdvectionScheme::MacCormack;
        p.fluid.pressure.solver = solver;
        let mut sim = Simulation::new(p).unwrap();
        let mut hist = Vec::new();
        for _ in 0..8 {
            sim.step(0.02).unwrap();
            hist.push(sim.state.fluid.vel.c.clone());
        }
        (hist, sim.state.fluid.pressure.clone())
    })
}

#[test]
fn one_and_two_threads_give_bitwise_identical_fields() {
    for solver in [PressureSolver::Mgpcg, PressureSolver::Pcg, PressureSolver::Relaxation] {
        let (a, pa) = run(1, solver);
        let (b, pb) = run(2, solver);
        assert!(a.iter().flatten().flatten().any(|&x| x != 0.0));
        for (s, (x, y)) in a.iter().zip(&b).enumerate() {
            for c in 0..3 {
                let same = x[c].iter().zip(&y[c]).all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same, "{solver:?}: component {c} differs at step {s}");
            }
        }
        assert!(
            pa.iter().zip(&pb).all(|(p, q)| p.to_bits() == q.to_bits()),
            "{solver:?}: pressure differs"
        );
    }
}
