//! Three textbook flows with exact solutions (e.g. Batchelor, *An Introduction to Fluid Dynamics*,
//! §4.2–4.3), quasi-1D in a channel periodic along x and z:
//! - plane Couette flow: a wall at y = H moving at U over a fixed wall at y = 0 gives the steady
//!   profile `u = U·y/H`;
//! - Stokes' first problem: a wall set impulsively moving at U under fluid at rest gives
//!   `u(y, t) = U·erfc(y / (2√(νt)))`; backward Euler's error falls like dt, and the default
//!   Crank–Nicolson is far more accurate at the coarser step;
//! - hydrostatic rest: a closed box under gravity stays at rest and its pressure rises downwards
//!   by exactly `ρ·g·dx` per cell.
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::grid::{Boundary, Face, GridDims};
use fiberflow_core::{SimParams, Simulation};

/// A channel `4 × n × 2` cells of height `h`, periodic in x and z, walls `bottom` at y = 0 and
/// `top` at y = h.
fn channel(n: usize, h: f32, nu: f32, bottom: Boundary, top: Boundary) -> Simulation {
    let dx = h / n as f32;
    let mut p = SimParams::new(GridDims::new(4, n, 2, dx));
    for f in [Face::XMin, Face::XMax, Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::Periodic);
    }
    p.boundaries.set(Face::YMin, bottom);
    p.boundaries.set(Face::YMax, top);
    p.fluid.density = 1.0;
    p.fluid.viscosity = nu;
    Simulation::new(p).unwrap()
}

/// `u` at the cell centres of one column (y = (j + ½)·dx).
fn column_u(sim: &Simulation) -> Vec<f32> {
    let d = sim.state.fluid.vel.dims;
    (0..d.n[1])
        .map(|j| sim.state.fluid.vel.c[0][d.face(0, 1, j, 0)])
        .collect()
}

/// Complementary error function (Abramowitz & Stegun 7.1.26 is too coarse here: a Chebyshev fit
/// with relative error < 1.2e-7, Numerical Recipes §6.2 `erfcc`).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

#[test]
fn couette_profile_is_linear() {
    let (n, h, u_wall, nu) = (32usize, 1.0f32, 0.5f32, 0.1f32);
    let lid = Boundary::MovingWall {
        velocity: [u_wall, 0.0, 0.0],
    };
    let mut sim = channel(n, h, nu, Boundary::NoSlip, lid);
    for _ in 0..600 {
        sim.step(0.05).unwrap(); // 30 s = 3 diffusion times H²/ν
    }
    let dx = h / n as f32;
    let worst = column_u(&sim)
        .iter()
        .enumerate()
        .map(|(j, &u)| (u - u_wall * (j as f32 + 0.5) * dx / h).abs() / u_wall)
        .fold(0.0f32, f32::max);
    println!("Couette 32 cells: worst error {worst:.2e} of U");
    assert!(worst < 1e-4, "worst error {worst} of the wall speed");
}

/// Largest `|u − U erfc(y/2√(νt))| / U` over the column at t = 1 s, for time step `dt` and the
/// viscosity's time integration `scheme`.
fn stokes_first_problem_error(dt: f32, scheme: ViscousTimeScheme) -> f64 {
    // ν = 0.01 m²/s: the layer 2√(νt) = 0.2 m at t = 1 s, in a channel 1 m high (the far wall is
    // free-slip and sees u ≈ U·erfc(5) ≈ 1.5e-12 U), 128 cells across (26 per layer).
    let (n, h, u_wall, nu) = (128usize, 1.0f32, 1.0f32, 0.01f32);
    let wall = Boundary::MovingWall {
        velocity: [u_wall, 0.0, 0.0],
    };
    let mut sim = channel(n, h, nu, wall, Boundary::FreeSlip);
    sim.params.fluid.viscous_time = scheme;
    let steps = (1.0 / dt).round() as usize;
    for _ in 0..steps {
        sim.step(dt).unwrap();
    }
    let t = sim.state.time;
    assert!((t - 1.0).abs() < 1e-6, "ran to t = {t}");
    let dx = (h / n as f32) as f64;
    column_u(&sim)
        .iter()
        .enumerate()
        .map(|(j, &u)| {
            let y = (j as f64 + 0.5) * dx;
            let exact = u_wall as f64 * erfc(y / (2.0 * (nu as f64 * t).sqrt()));
            (u as f64 - exact).abs() / u_wall as f64
        })
        .fold(0.0, f64::max)
}

#[test]
fn impulsively_started_wall_follows_the_erfc_profile_and_converges_in_dt() {
    let coarse = stokes_first_problem_error(0.02, ViscousTimeScheme::BackwardEuler);
    let fine = stokes_first_problem_error(0.01, ViscousTimeScheme::BackwardEuler);
    let cn = stokes_first_problem_error(0.02, ViscousTimeScheme::CrankNicolson);
    println!(
        "Stokes' first problem at t = 1 s: backward Euler worst error {coarse:.2e} U (dt 0.02), {fine:.2e} U \
         (dt 0.01), ratio {:.2}; Crank–Nicolson {cn:.2e} U (dt 0.02)",
        coarse / fine
    );
    assert!(
        cn < 0.2 * coarse,
        "Crank–Nicolson {cn:e} vs backward Euler {coarse:e} at dt = 0.02 s"
    );
    assert!(fine < 0.01, "worst error {fine} of U at dt = 0.01 s");
    assert!(
        coarse / fine > 1.6,
        "backward Euler is first order: error ratio {} for dt halved",
        coarse / fine
    );
}

/// Run a closed box of fluid at rest under gravity (optionally around a sphere) for 50 steps of
/// 0.01 s with the pressure tolerance `tol`; returns (max |u| in m/s after 50 and after 10 steps, worst relative error of the
/// pressure step per cell).
fn hydrostatic_box(tol: f64, with_sphere: bool) -> (f32, f32, f64) {
    let (n, dx, rho, g) = (16usize, 0.05f32, 1000.0f32, 9.81f32);
    let mut p = SimParams::new(GridDims::new(n, n, n, dx));
    p.fluid.density = rho;
    p.fluid.viscosity = 1e-6;
    p.fluid.body_acceleration = [0.0, 0.0, -g];
    p.fluid.pressure.tolerance = tol;
    if with_sphere {
        p.obstacles.push(fiberflow_core::grid::Obstacle::Sphere {
            center: [0.4, 0.4, 0.4],
            radius: 0.17,
        });
    }
    let mut sim = Simulation::new(p).unwrap();
    let speed = |sim: &Simulation| {
        sim.state
            .fluid
            .vel
            .c
            .iter()
            .flatten()
            .fold(0.0f32, |m, &v| m.max(v.abs()))
    };
    let mut at_10 = 0.0;
    for s in 0..50 {
        sim.step(0.01).unwrap();
        if s == 9 {
            at_10 = speed(&sim);
        }
    }
    let vmax = speed(&sim);
    let pr = &sim.state.fluid.pressure;
    let cell = |i: usize, j: usize, k: usize| pr[i + n * (j + n * k)] as f64;
    let step = (rho * g * dx) as f64;
    let mut worst = 0.0f64;
    let solid = |i: usize, j: usize, k: usize| sim.geometry.flags.is_solid(i, j, k);
    for k in 0..n - 1 {
        for j in 0..n {
            for i in 0..n {
                if !solid(i, j, k) && !solid(i, j, k + 1) {
                    worst = worst.max(((cell(i, j, k) - cell(i, j, k + 1)) / step - 1.0).abs());
                }
            }
        }
    }
    (vmax, at_10, worst)
}

#[test]
fn closed_box_under_gravity_stays_at_rest_with_hydrostatic_pressure() {
    // Each step adds g·dt ≈ 0.1 m/s and takes it out again with the pressure gradient. The two
    // start-up steps (plain Chorin splitting, no previous pressure yet) leave ~3e-5·g·dt;
    // after them the balance is exact and nothing grows.
    // The same with a sphere in the box (Neumann faces inside the domain).
    for (tol, sphere) in [(1e-5, false), (1e-8, false), (1e-5, true)] {
        let (vmax, at_10, worst) = hydrostatic_box(tol, sphere);
        println!(
            "hydrostatic{}, tolerance {tol:.0e}: max |u| {vmax:.2e} m/s (after 10 steps {at_10:.2e}), worst Δp/(ρ g dx) − 1 = {worst:.1e}",
            if sphere { " around a sphere" } else { "" }
        );
        assert!(
            vmax < 1e-4 * 0.0981,
            "tolerance {tol:e}: fluid at rest moved, max |u| = {vmax} m/s"
        );
        assert!(
            vmax <= 1.05 * at_10,
            "tolerance {tol:e}: spurious current grows: {at_10} → {vmax} m/s"
        );
        assert!(
            worst < 1e-4,
            "tolerance {tol:e}: pressure step per cell off by {worst} of ρ g dx"
        );
    }
}
