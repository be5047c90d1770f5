//! Pulsatile channel flow: Womersley's solution between parallel plates. A body acceleration
//! `a(t) = A sin ωt` along x (an oscillating pressure gradient) drives fluid between no-slip walls
//! at y = 0 and y = h, periodic in x and z. The periodic state is (Womersley 1955; Landau &
//! Lifshitz, Fluid Mechanics §24)
//! `u(y, t) = Im{ A/(iω) · [1 − cosh(κη)/cosh(κh/2)] · e^{iωt} }`, `η = y − h/2`, `κ = (1 + i)·√(ω/2ν)`,
//! at Womersley number `α = (h/2)·√(ω/ν) = 5`: a flat core lagging the forcing by nearly 90° and
//! Stokes layers of thickness `√(2ν/ω) ≈ 0.28·h/2` at the walls, where the flow leads the core.
//! Started from the exact state at t = 0 and run one period, the profile stays within 2% of the
//! peak velocity at every sampled phase.
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::forcing_schedule::BodyOscillation;
use fiberflow_core::grid::{Boundary, Face, GridDims};
use fiberflow_core::{SimParams, Simulation};

#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
    }
    fn cosh(self) -> C {
        C(self.0.cosh() * self.1.cos(), self.0.sinh() * self.1.sin())
    }
}

const NU: f64 = 1e-6;
const H: f64 = 0.01;
const ALPHA: f64 = 5.0;
const A: f64 = 0.01;

fn omega() -> f64 {
    ALPHA * ALPHA * NU / (H / 2.0).powi(2)
}

/// Exact u (m/s) at height y (m) and time t (s).
fn womersley(y: f64, t: f64) -> f64 {
    let w = omega();
    let k = (w / (2.0 * NU)).sqrt();
    let kappa = C(k, k);
    let ratio = kappa
        .mul(C(y - H / 2.0, 0.0))
        .cosh()
        .div(kappa.mul(C(H / 2.0, 0.0)).cosh());
    let amp = C(0.0, -A / w).mul(C(1.0 - ratio.0, -ratio.1)); // A/(iω)·(1 − ratio)
    amp.mul(C((w * t).cos(), (w * t).sin())).1
}

#[test]
fn womersley_flow_at_alpha_5_matches_the_analytic_profile_within_2_percent_of_the_peak() {
    let ny = 32;
    let dx = H / ny as f64;
    let mut p = SimParams::new(GridDims::new(4, ny, 4, dx as f32));
    for f in [Face::XMin, Face::XMax, Face::ZMin, Face::ZMax] {
        p.boundaries.set(f, Boundary::Periodic);
    }
    p.fluid.viscosity = NU as f32;
    p.fluid.viscous_time = ViscousTimeScheme::CrankNicolson;
    let period = std::f64::consts::TAU / omega();
    p.fluid.body_oscillation = Some(BodyOscillation {
        mean: [0.0; 3],
        amplitude: [A, 0.0, 0.0],
        period,
    });
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.fill_with(|a, x| {
        if a == 0 {
            womersley(x[1] as f64, 0.0) as f32
        } else {
            0.0
        }
    });
    let steps = 400;
    let dt = (period / steps as f64) as f32;
    let dims = sim.params.grid;
    // Peak of |u| over the channel and the period.
    let mut peak = 0.0f64;
    for s in 0..200 {
        for j in 0..=100 {
            peak = peak.max(womersley(H * j as f64 / 100.0, period * s as f64 / 200.0).abs());
        }
    }
    let mut worst = 0.0f64;
    for s in 1..=steps {
        sim.step(dt).unwrap();
        if s % 25 == 0 {
            let t = sim.state.time;
            for j in 0..ny {
                let u = sim.state.fluid.vel.c[0][dims.face(0, 1, j, 1)] as f64;
                let y = (j as f64 + 0.5) * dx;
                worst = worst.max((u - womersley(y, t)).abs());
            }
        }
    }
    println!(
        "Womersley α = 5: peak {peak:.4e} m/s, max error {:.3}% of it",
        100.0 * worst / peak
    );
    assert!(
        worst < 0.02 * peak,
        "max error {:.3}% of the peak",
        100.0 * worst / peak
    );
    // The core lags the forcing: at t = 0 (forcing 0, rising) the centre flows backwards.
    assert!(womersley(H / 2.0, 0.0) < -0.5 * peak);
}
