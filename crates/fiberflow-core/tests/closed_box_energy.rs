//! A closed no-slip box with a random (projected) initial velocity and no forcing: the normal
//! velocity on every wall stays exactly zero (no flux), and the kinetic energy never increases
//! from one step to the next, for each advection scheme.
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::GridDims;
use fiberflow_core::{SimParams, Simulation};
use rand::{Rng, SeedableRng};

fn check(scheme: AdvectionScheme) {
    let n = 16;
    let mut p = SimParams::new(GridDims::new(n, n, n, 1.0 / n as f32));
    p.fluid.density = 1.0;
    p.fluid.viscosity = 1e-3;
    p.fluid.advection = scheme;
    p.fluid.pressure.tolerance = 1e-8;
    let mut sim = Simulation::new(p).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for a in 0..3 {
        for u in sim.state.fluid.vel.c[a].iter_mut() {
            *u = rng.gen_range(-1.0..1.0);
        }
    }
    sim.step(1e-6).unwrap(); // projects the random field
    let mut e_prev = sim.diagnostics.kinetic_energy;
    let dt = 0.5 / n as f32;
    for s in 0..40 {
        let e = sim.step(dt).unwrap().kinetic_energy;
        assert!(
            e <= e_prev * (1.0 + 1e-7),
            "{scheme:?}: KE rose at step {s}: {e_prev} -> {e}"
        );
        e_prev = e;
        let d = sim.state.fluid.vel.dims;
        for k in 0..n {
            for j in 0..n {
                for (a, lo, hi) in [
                    (0, d.face(0, 0, j, k), d.face(0, n, j, k)),
                    (1, d.face(1, j, 0, k), d.face(1, j, n, k)),
                    (2, d.face(2, j, k, 0), d.face(2, j, k, n)),
                ] {
                    assert_eq!(sim.state.fluid.vel.c[a][lo], 0.0);
                    assert_eq!(sim.state.fluid.vel.c[a][hi], 0.0);
                }
            }
        }
    }
    assert!(e_prev > 0.0);
}

#[test]
fn closed_box_energy_never_increases_semi_lagrangian() {
    check(AdvectionScheme::SemiLagrangian);
}

#[test]
fn closed_box_energy_never_increases_maccormack() {
    check(AdvectionScheme::MacCormack);
}
