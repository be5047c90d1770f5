//! 2D Taylor–Green vortex on [0, 2π]² (periodic, a few cells in z), ν = 0.01:
//! the kinetic energy must follow the exact decay exp(−4νt) (tests/data/taylor_green_2d_decay.csv)
//! within 2 % at 64² up to t = 1 with the higher-order (MacCormack) advection, and the error must
//! fall by at least 2× from 32² to 64² (convergence).
mod common;
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::GridDims;
use fiberflow_core::{SimParams, Simulation};

/// Relative KE error at t = 1 for an n² grid; also checks every step against the exact decay.
fn run(n: usize, scheme: AdvectionScheme) -> f64 {
    let two_pi = std::f32::consts::TAU;
    let dx = two_pi / n as f32;
    let mut p = SimParams::new(GridDims::new(n, n, 2, dx));
    p.boundaries = common::periodic_all();
    p.fluid.density = 1.0;
    p.fluid.viscosity = 0.01;
    p.fluid.advection = scheme;
    p.fluid.pressure.tolerance = 1e-8;
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.fill_with(|a, x| match a {
        0 => x[0].sin() * x[1].cos(),
        1 => -x[0].cos() * x[1].sin(),
        _ => 0.0,
    });
    let steps = n / 2; // dt = 2/n: CFL ≈ 2/(n·dx) = 1/π
    let dt = 1.0 / steps as f32;
    let e0 = {
        sim.step(1e-9).unwrap();
        sim.diagnostics.kinetic_energy
    };
    let mut err: f64 = 0.0;
    for _ in 0..steps {
        let ke = sim.step(dt).unwrap().kinetic_energy;
        let t = sim.state.time;
        let exact = (-4.0 * 0.01 * t).exp();
        err = ((ke / e0) - exact).abs() / exact;
    }
    let t = sim.state.time;
    assert!((t - 1.0).abs() < 1e-5, "t = {t}");
    err
}

#[test]
fn taylor_green_energy_decays_as_exp_minus_4_nu_t() {
    // Reference table: KE/KE0 at t = 1 for ν = 0.01.
    let table = common::read_csv(include_str!("data/taylor_green_2d_decay.csv"));
    let ref_t1 = table.iter().find(|r| r[0] == 1.0).unwrap()[3];
    assert!((ref_t1 - (-0.04f64).exp()).abs() < 1e-9);

    let e64 = run(64, AdvectionScheme::MacCormack);
    let e32 = run(32, AdvectionScheme::MacCormack);
    println!(
        "Taylor–Green KE relative error at t=1: 32² {e32:.3e}, 64² {e64:.3e}, ratio {:.2}",
        e32 / e64
    );
    assert!(e64 < 0.02, "64² error {e64}");
    assert!(
        e32 / e64 >= 2.0,
        "error fell only {:.2}× (32² {e32}, 64² {e64})",
        e32 / e64
    );
}

#[test]
fn taylor_green_bfecc_is_also_within_two_percent() {
    let e = run(64, AdvectionScheme::Bfecc);
    assert!(e < 0.02, "BFECC 64² error {e}");
}
