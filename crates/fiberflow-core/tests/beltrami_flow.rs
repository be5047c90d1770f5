//! 3D exact decaying flow: the Arnold–Beltrami–Childress flow on the periodic box [0, 2π]³
//! (`scenes::beltrami_flow`, ν = 0.1), an exact Navier–Stokes solution that decays as exp(−ν t),
//! run to 50% kinetic-energy decay (t = ln 2 / 2ν ≈ 3.47 s) at a fixed CFL number of 0.5.
//!
//! The error is the root-mean-square deviation of the face velocities from the exact field,
//! relative to the peak speed (3 m/s); the largest deviation is printed beside it. With the
//! default schemes (clamped-cubic semi-Lagrangian advection, Crank–Nicolson viscosity) the error
//! at 64³ must be below 0.5% and fall at order ≥ 1.8 from 32³ to 64³, while backward-Euler
//! viscosity caps the order near one. Trilinear semi-Lagrangian must show what the cubic
//! sampling fixes; MacCormack and the flux-form (momentum-conserving) scheme are second order too
//! (the latter checked from 16³ to 32³, where it is cheap).
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::MacVelocity;
use fiberflow_core::scenes::{beltrami_flow, beltrami_velocity, BELTRAMI_NU};
use fiberflow_core::Simulation;

mod common;

/// Peak speed of the initial field: |u|² = 3 + 2(sin z cos y + sin x cos z + sin y cos x) ≤ 9.
const PEAK: f64 = 3.0;

/// (rms, max) error relative to the peak speed at 50% energy decay on an n³ grid, with the time
/// step of CFL 0.5 divided by `refine`.
fn beltrami_error(n: usize, refine: usize, scheme: AdvectionScheme, visc: ViscousTimeScheme) -> (f64, f64) {
    let (e, _) = beltrami_run(n, refine, scheme, visc);
    e
}

/// [`beltrami_error`] and the final velocity.
fn beltrami_run(
    n: usize,
    refine: usize,
    scheme: AdvectionScheme,
    visc: ViscousTimeScheme,
) -> ((f64, f64), MacVelocity) {
    let mut p = beltrami_flow(n);
    p.fluid.advection = scheme;
    p.fluid.viscous_time = visc;
    let dx = p.grid.dx as f64;
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.fill_with(|a, x| beltrami_velocity(a, x, 0.0));
    let t_end = 2f64.ln() / (2.0 * BELTRAMI_NU);
    let steps = ((t_end / (0.5 * dx / PEAK)).ceil() as usize) * refine;
    let dt = (t_end / steps as f64) as f32;
    for _ in 0..steps {
        sim.step(dt).unwrap();
    }
    let t = sim.state.time;
    let vel = &sim.state.fluid.vel;
    let dims = vel.dims;
    let (mut max, mut sq, mut count) = (0.0f64, 0.0f64, 0usize);
    for a in 0..3 {
        let s = dims.face_shape(a);
        for k in 0..s[2] {
            for j in 0..s[1] {
                for i in 0..s[0] {
                    let v = vel.c[a][i + s[0] * (j + s[1] * k)];
                    let e = (v - beltrami_velocity(a, dims.face_pos(a, i, j, k), t)).abs() as f64;
                    max = max.max(e);
                    sq += e * e;
                    count += 1;
                }
            }
        }
    }
    let (rms, max) = ((sq / count as f64).sqrt() / PEAK, max / PEAK);
    println!(
        "Beltrami {n}³, dt/{refine}, {scheme:?} + {visc:?}: rms {:.4}%, max {:.4}%",
        100.0 * rms,
        100.0 * max
    );
    ((rms, max), sim.state.fluid.vel)
}

/// RMS difference of two velocity fields relative to the peak speed.
fn rms_difference(a: &MacVelocity, b: &MacVelocity) -> f64 {
    common::rms_difference(a, b, PEAK)
}

/// Error against the exact field, and difference between successive halvings, for the time step
/// of CFL 0.5 halved twice on an n³ grid.
fn halvings(n: usize, scheme: AdvectionScheme) -> (Vec<f64>, Vec<f64>) {
    let runs: Vec<_> = [1, 2, 4]
        .iter()
        .map(|&r| beltrami_run(n, r, scheme, ViscousTimeScheme::CrankNicolson))
        .collect();
    let errors: Vec<f64> = runs.iter().map(|((rms, _), _)| *rms).collect();
    let diffs: Vec<f64> = runs.windows(2).map(|w| rms_difference(&w[0].1, &w[1].1)).collect();
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ");
    let ratio = |v: &[f64]| {
        v.windows(2)
            .map(|w| format!("{:.2}", w[0] / w[1]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "{scheme:?} {n}³, dt, dt/2, dt/4: errors {} (falls {}×), |u(dt) − u(dt/2)| {} (falls {}×)",
        list(&errors),
        ratio(&errors),
        list(&diffs),
        ratio(&diffs)
    );
    (errors, diffs)
}

/// The time step alone refined (dt of CFL 0.5 halved twice) on a fixed 32³ grid for the
/// second-order schemes, about 4 min on 2 cores:
/// `cargo test --release -p fiberflow-core --test beltrami_flow -- --ignored --nocapture`.
///
/// At this grid the errors against the exact field are set by the grid spacing, so they do not
/// fall with dt. What changes with dt is the semi-Lagrangian interpolation error, whose term in
/// c|c| (c = u·dt/dx, see `tests/beltrami_time_order.rs`) is O(dx·dt) per unit time: the
/// differences between successive halvings must fall at first order (about 2×, between 1.6× and
/// 3×), not at the 4× of a second-order time error.
#[test]
#[ignore]
fn halving_the_time_step_changes_the_semi_lagrangian_results_at_first_order() {
    for scheme in [
        AdvectionScheme::SemiLagrangianCubic,
        AdvectionScheme::MacCormack,
        AdvectionScheme::Bfecc,
    ] {
        let (_, d) = halvings(32, scheme);
        let fall = d[0] / d[1];
        assert!(
            (1.6..3.0).contains(&fall),
            "{scheme:?}: successive differences fall {fall:.2}×"
        );
    }
}

#[test]
fn the_default_schemes_are_within_half_a_percent_at_64_and_converge_at_second_order() {
    let d = fiberflow_core::fluid::FluidParams::default();
    assert_eq!(d.viscous_time, ViscousTimeScheme::CrankNicolson);
    assert_eq!(
        d.advection.expected_order(d.viscous_time),
        2,
        "what `fiberflow info` reports"
    );
    let (e32, _) = beltrami_error(32, 1, d.advection, d.viscous_time);
    let (e64, _) = beltrami_error(64, 1, d.advection, d.viscous_time);
    let order = (e32 / e64).log2();
    println!("default schemes: observed order {order:.2}");
    assert!(e64 < 0.005, "64³ error {:.4}%", 100.0 * e64);
    assert!(order >= 1.8, "observed order {order:.2} (32³ {e32:.3e}, 64³ {e64:.3e})");
}

#[test]
fn trilinear_semi_lagrangian_is_first_order_and_far_more_diffusive() {
    let (e32, _) = beltrami_error(32, 1, AdvectionScheme::SemiLagrangian, ViscousTimeScheme::CrankNicolson);
    let (c32, _) = beltrami_error(
        32,
        1,
        AdvectionScheme::SemiLagrangianCubic,
        ViscousTimeScheme::CrankNicolson,
    );
    assert!(e32 > 10.0 * c32, "trilinear {e32:.3e} vs cubic {c32:.3e}");
}

#[test]
fn maccormack_with_crank_nicolson_is_second_order_too() {
    let (e32, _) = beltrami_error(32, 1, AdvectionScheme::MacCormack, ViscousTimeScheme::CrankNicolson);
    let (e64, _) = beltrami_error(64, 1, AdvectionScheme::MacCormack, ViscousTimeScheme::CrankNicolson);
    let order = (e32 / e64).log2();
    assert!(
        e64 < 0.005 && order >= 1.6,
        "MacCormack: 64³ {e64:.3e}, order {order:.2}"
    );
}

#[test]
fn backward_euler_viscosity_caps_the_order_near_one() {
    let adv = AdvectionScheme::SemiLagrangianCubic;
    assert_eq!(adv.expected_order(ViscousTimeScheme::BackwardEuler), 1);
    let (be32, _) = beltrami_error(32, 1, adv, ViscousTimeScheme::BackwardEuler);
    let (be64, _) = beltrami_error(64, 1, adv, ViscousTimeScheme::BackwardEuler);
    let order = (be32 / be64).log2();
    assert!(be64 < 0.005, "64³ error {:.4}%", 100.0 * be64);
    assert!(order < 1.5, "backward Euler order {order:.2}");
}

#[test]
fn the_flux_form_scheme_converges_at_second_order_on_the_beltrami_flow() {
    let visc = ViscousTimeScheme::CrankNicolson;
    let (e16, _) = beltrami_error(16, 1, AdvectionScheme::Conservative, visc);
    let (e32, _) = beltrami_error(32, 1, AdvectionScheme::Conservative, visc);
    let order = (e16 / e32).log2();
    println!("flux form: observed order {order:.2}");
    assert!(
        e32 < 0.001 && order >= 1.8,
        "16³ {e16:.3e}, 32³ {e32:.3e}, order {order:.2}"
    );
}
