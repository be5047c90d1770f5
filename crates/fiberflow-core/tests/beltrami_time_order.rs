//! The time step's error on its own, on the steady inviscid Arnold–Beltrami–Childress flow
//! (`scenes::beltrami_flow` with ν = 0: `u = (sin z + cos y, sin x + cos z, sin y + cos x)` with
//! the pressure −|u|²/2 balancing (u·∇)u exactly), run to t = 1 s on a fixed grid with the time
//! step of CFL 0.5 halved twice.
//!
//! What the halving measures depends on the scheme:
//! - The flux-form scheme is a method of lines (its spatial error does not depend on dt), so the
//!   differences between successive halvings are the time error of the step: splitting, pressure
//!   increment, start-up and the Runge–Kutta substeps. They must fall at least 3× per halving
//!   (second order). Halved once more (dt/8) they reach the f32 round-off floor of ~2e-6, which
//!   a single ulp of noise on the initial field, grown over the run, shows the size of.
//! - A semi-Lagrangian scheme interpolates once per step at a displacement of c = u·dt/dx cells,
//!   and the Catmull–Rom error per step, dx³·u'''·c(1 − |c|)(1 − 2|c|)/6, holds a term in c|c|:
//!   per unit time an error ∝ dx·dt·u|u|·u''' that halves with dt at a fixed grid although the
//!   scheme converges at second order at a fixed CFL number (`tests/beltrami_flow.rs`). It is an
//!   interpolation error, not a time error: at a fixed dt it falls with the grid spacing, which a
//!   time error would not.
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::MacVelocity;
use fiberflow_core::scenes::{beltrami_flow, beltrami_velocity};
use fiberflow_core::Simulation;

mod common;

/// Peak speed of the field (m/s).
const PEAK: f64 = 3.0;

/// The velocity after `steps` equal steps to `t_end` on an n³ grid, inviscid, from the exact field.
fn run(n: usize, steps: usize, scheme: AdvectionScheme, t_end: f64) -> MacVelocity {
    let mut p = beltrami_flow(n);
    p.fluid.advection = scheme;
    p.fluid.viscosity = 0.0;
    p.fluid.pressure.tolerance = 1e-10;
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.fill_with(|a, x| beltrami_velocity(a, x, 0.0));
    let dt = (t_end / steps as f64) as f32;
    for _ in 0..steps {
        sim.step(dt).unwrap();
    }
    sim.state.fluid.vel
}

/// Steps of CFL 0.5 (at the peak speed) to `t_end` on an n³ grid.
fn cfl_half_steps(n: usize, t_end: f64) -> usize {
    let dx = std::f64::consts::TAU / n as f64;
    (t_end / (0.5 * dx / PEAK)).ceil() as usize
}

/// RMS difference of two velocity fields relative to the peak speed.
fn rms_difference(a: &MacVelocity, b: &MacVelocity) -> f64 {
    common::rms_difference(a, b, PEAK)
}

/// The numbers in scientific notation.
fn sci(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ")
}

/// RMS deviation from the exact (steady) field relative to the peak speed.
fn rms_error(v: &MacVelocity) -> f64 {
    let mut exact = MacVelocity::zeros(v.dims);
    exact.fill_with(|a, x| beltrami_velocity(a, x, 0.0));
    rms_difference(v, &exact)
}

#[test]
fn the_flux_form_step_is_second_order_in_time_on_a_fixed_grid() {
    let (n, t_end) = (32, 1.0);
    let s = cfl_half_steps(n, t_end);
    let v: Vec<_> = [1, 2, 4]
        .iter()
        .map(|&r| run(n, r * s, AdvectionScheme::Conservative, t_end))
        .collect();
    let d: Vec<f64> = v.windows(2).map(|w| rms_difference(&w[0], &w[1])).collect();
    println!("flux form {n}³: |u(dt) − u(dt/2)| for dt, dt/2: {}", sci(&d));
    assert!(d[0] >= 3.0 * d[1], "time error per halving {}", sci(&d));
}

#[test]
fn at_a_fixed_time_step_the_semi_lagrangian_errors_fall_with_the_grid_spacing() {
    let t_end = 1.0;
    let s = cfl_half_steps(32, t_end);
    let cubic = AdvectionScheme::SemiLagrangianCubic;
    // dt halved twice on 32³: the cubic's error halves with dt ...
    let e: Vec<f64> = [1, 2, 4]
        .iter()
        .map(|&r| rms_error(&run(32, r * s, cubic, t_end)))
        .collect();
    println!("cubic 32³ for dt, dt/2, dt/4: {}", sci(&e));
    for w in e.windows(2) {
        assert!(w[0] > 1.5 * w[1], "error per halving of dt {}", sci(&e));
    }
    // ... and at a fixed dt every semi-Lagrangian scheme's error falls about 2× with a twice
    // finer grid, where a time error would stay (O(dx·dt): 2×; O(dx²): 4×).
    for scheme in [cubic, AdvectionScheme::MacCormack, AdvectionScheme::Bfecc] {
        let fine = if scheme == cubic {
            e[0]
        } else {
            rms_error(&run(32, s, scheme, t_end))
        };
        let coarse = rms_error(&run(16, s, scheme, t_end));
        println!("{scheme:?} at the dt of CFL 0.5 on 32³: 16³ {coarse:.3e}, 32³ {fine:.3e}");
        assert!(coarse >= 1.8 * fine, "{scheme:?}: 16³ {coarse:.3e} vs 32³ {fine:.3e}");
    }
}

/// The same at 64³ and to t = 3.47 s against 32³ at the same dt (about 2 min on 2 cores):
/// `cargo test --release -p fiberflow-core --test beltrami_time_order -- --ignored --nocapture`.
#[test]
#[ignore]
fn at_a_fixed_time_step_the_cubic_step_error_falls_with_the_grid_spacing_at_64() {
    let t_end = 2f64.ln() / 0.2;
    let cubic = AdvectionScheme::SemiLagrangianCubic;
    let s = cfl_half_steps(64, t_end);
    let fine = rms_error(&run(64, s, cubic, t_end));
    let coarse = rms_error(&run(32, s, cubic, t_end));
    println!("cubic at the dt of CFL 0.5 on 64³: 32³ {coarse:.3e}, 64³ {fine:.3e}");
    assert!(
        coarse >= 2.0 * fine,
        "32³ {coarse:.3e} vs 64³ {fine:.3e} at the same dt"
    );
}
