//! The same run with 1 and 2 rayon threads gives bitwise-identical velocity and pressure
//! (inflow, outflow, an obstacle, MacCormack advection, viscosity, MGPCG).
use fiberflow_core::fluid::{AdvectionScheme, PressureSolver};
use fiberflow_core::grid::{Boundary, Face, GridDims, InflowProfile, Obstacle};
use fiberflow_core::{SimParams, Simulation};

fn run(threads: usize, solver: PressureSolver) -> (Vec<[Vec<f32>; 3]>, Vec<f32>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let n = 20;
        let dx = 0.05;
        let mut p = SimParams::new(GridDims::new(n, n, n, dx));
        p.boundaries.set(
            Face::YMin,
            Boundary::Inflow {
                speed: 0.5,
                profile: InflowProfile::Disk {
                    center: [0.5, 0.0, 0.5],
                    radius: 0.2,
                },
            },
        );
        p.boundaries.set(Face::YMax, Boundary::Outflow);
        p.obstacles.push(Obstacle::Sphere {
            center: [0.5, 0.55, 0.5],
            radius: 0.15,
        });
        p.fluid.viscosity = 1e-3;
        p.fluid.advection = AdvectionScheme::MacCormack;
        p.fluid.pressure.solver = solver;
        p.fluid.body_acceleration = [0.0, 0.3, 0.0];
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
