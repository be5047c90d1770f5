//! Terminal velocity of a stiff rod settling broadside under the cylinder drag law.
//!
//! One-way coupled (fluid at rest; the drag on the rod only): at Re_d = U·d/ν = 0.1, 10 and 1000
//! the rod's speed after ~30 drag times is within 1% of the speed at which the published law's
//! drag per length, max(½ρ C_n d U², 4πμU/(ln(2L/a) + ½)) with White's C_n = 1 + 10 Re^(−2/3),
//! balances its weight net of buoyancy, with c·dt/m ≈ 1. The plain exponential relaxation, which
//! ignores the weight within the step, settles faster than that by more than 5% at the same dt.
//!
//! Two-way coupled: a rod spanning a periodic box (an infinite cylinder; radius 0.5 mm, a tenth of
//! the coarse cell), settling through fluid at rest whose total weight balance is kept by an
//! upward body force equal to the rod's net weight: its speed relative to the fluid's mean, over
//! the last quarter of 0.12 m of fall, is within 5% of the law's terminal speed at dx and dx/2
//! and the two within 5% of each other, at Re_d = 0.1, 10 and 1000. At Re_d = 0.1 the law is
//! Kaplun's Oseen drag, the Oseen length ν/U is ten diameters, one coarse cell (a grid Reynolds
//! number U·dx/ν of 1 and ½), and the box is 24 Oseen lengths wide across the fall (at 12 the
//! periodic neighbours slow the rod by another 4%); uncorrected for its self-induced velocity
//! (`coupling::self_induced`) the rod falls 28% and 40% too fast.

mod common;
mod common_coupling;
use fiberflow_core::coupling::{CouplingMode, DragIntegration, DragLaw};
use fiberflow_core::fibers::{FiberMaterial, StretchStiffness};
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::GridDims;
use fiberflow_core::{SimParams, Simulation};
use std::f64::consts::PI;

const RHO: f64 = 1000.0;
const G: f64 = 9.81;
const A: f64 = 2e-3;
const LEN: f64 = 0.1;

/// The published normal drag coefficient at `re`: Kaplun's Oseen drag
/// `(8π/Re) ε (1 − 0.87 ε²)`, `ε = 1/(½ − γ + ln(8/Re))`, below Re = 1 where it is the larger,
/// White's `1 + 10 Re^(−2/3)` otherwise.
fn normal_cd(re: f64) -> f64 {
    let white = 1.0 + 10.0 * re.powf(-2.0 / 3.0);
    if re >= 1.0 {
        return white;
    }
    let eps = 1.0 / (0.5 - 0.577_215_664_9 + (8.0 / re).ln());
    white.max(8.0 * PI / re * eps * (1.0 - 0.87 * eps * eps))
}

/// The published law's drag per length (N/m) at broadside speed `u` of a rod of radius `a` and
/// length `len` in a fluid of viscosity `nu`: ½ρ C_n d u², floored by Cox's slender-body drag.
fn law_per_length(u: f64, nu: f64, a: f64, len: f64) -> f64 {
    let d = 2.0 * a;
    let cox = 4.0 * PI * RHO * nu * u / ((2.0 * len / a).ln() + 0.5);
    (0.5 * RHO * normal_cd(u * d / nu) * d * u * u).max(cox)
}

/// The law's drag per length (N/m) on the one-way rod at broadside speed `u`.
fn drag_per_length(u: f64, nu: f64) -> f64 {
    law_per_length(u, nu, A, LEN)
}

/// Settle a rod whose terminal Reynolds number is `re` in a fluid of viscosity `nu`; returns
/// (measured, expected) speeds.
fn settle(re: f64, nu: f64, integration: DragIntegration) -> (f64, f64) {
    let u = re * nu / (2.0 * A);
    // Net weight per length equal to the drag at u: fiber density from it.
    let q = drag_per_length(u, nu);
    let rho_f = RHO + q / (G * PI * A * A);
    let m_per_len = rho_f * PI * A * A;
    let dt = m_per_len * u / q; // c·dt/m = 1 at the terminal state
    let mut p = SimParams::new(GridDims::new(8, 8, 8, 0.025));
    p.boundaries = common::periodic_all();
    p.fluid.density = RHO as f32;
    p.fluid.viscosity = nu as f32;
    p.fluid.advection = AdvectionScheme::None;
    p.coupling.mode = CouplingMode::OneWay;
    p.coupling.integration = integration;
    p.fibers.gravity = [0.0, 0.0, -G as f32];
    p.fibers.penalty_stiffness = 0.0;
    p.blowup_factor = 0.0;
    let mut sim = Simulation::new(p).unwrap();
    let mat = FiberMaterial {
        linear_density: m_per_len as f32,
        radius: A as f32,
        stretch: StretchStiffness::AxialRigidity(1e4),
        bending_stiffness: 1.0,
        drag: DragLaw::Cylinder {
            normal_cd: None,
            tangential_cd: None,
        },
        ..Default::default()
    };
    sim.state
        .fibers
        .add_straight([0.05, 0.1, 0.1], [1.0, 0.0, 0.0], LEN as f32, 11, mat)
        .unwrap();
    for _ in 0..60 {
        sim.step(dt as f32).unwrap();
    }
    let f = &sim.state.fibers;
    let vz = f.vel.iter().map(|v| -v[2] as f64).sum::<f64>() / f.vel.len() as f64;
    (vz, u)
}

#[test]
fn a_rod_settles_broadside_at_the_cylinder_laws_terminal_speed() {
    // Viscosities that keep the density contrast resolvable in f32 (≥ 5 kg/m³).
    for (re, nu) in [(0.1, 1e-4), (10.0, 1e-5), (1000.0, 1e-6)] {
        let (got, want) = settle(re, nu, DragIntegration::ExponentialWithForces);
        let (plain, _) = settle(re, nu, DragIntegration::Exponential);
        eprintln!(
            "Re_d {re}: terminal speed {got:.4e} m/s vs the law's {want:.4e} ({:+.2}%); plain exponential {:+.1}%",
            100.0 * (got / want - 1.0),
            100.0 * (plain / want - 1.0)
        );
        assert!((got / want - 1.0).abs() < 0.01, "Re {re}: {got} vs {want}");
        assert!(
            plain / want - 1.0 > 0.05,
            "Re {re}: the plain relaxation is already right ({plain})"
        );
    }
}

/// Two-way: a rod spanning a periodic box settles broadside at Re_d `re` on a grid of spacing
/// `dx` in a box `lx` wide across the fall; returns its speed relative to the fluid's mean over the law's terminal speed.
fn settle_two_way(re: f64, dx: f64, lx: f64) -> f64 {
    const AR: f64 = 5e-4;
    const SPAN: f64 = 0.08;
    let d = 2.0 * AR;
    let u = 0.1;
    let nu = u * d / re;
    let q = law_per_length(u, nu, AR, SPAN);
    let rho_f = RHO + q / (G * PI * AR * AR);
    let cells = |len: f64| (len / dx).round() as usize;
    let lz = 0.24;
    let mut p = SimParams::new(GridDims::new(cells(lx), cells(SPAN), cells(lz), dx as f32));
    p.boundaries = common::periodic_all();
    p.fluid.density = RHO as f32;
    p.fluid.viscosity = nu as f32;
    p.coupling.integration = DragIntegration::ExponentialWithForces;
    p.fibers.gravity = [0.0, 0.0, -G as f32];
    p.fibers.penalty_stiffness = 0.0;
    p.blowup_factor = 0.0;
    // The fluid carries the rod's net weight back up: no net force on the periodic box.
    let net_weight = q * SPAN;
    p.fluid.body_acceleration = [0.0, 0.0, (net_weight / (RHO * lx * SPAN * lz)) as f32];
    let mut sim = Simulation::new(p).unwrap();
    let n = (2.0 * SPAN / dx).round() as usize;
    let spacing = SPAN / n as f64;
    let mat = common_coupling::cylinder_rod(rho_f, AR, 1e4, 1e-3);
    let length = ((n - 1) as f64 * spacing) as f32;
    let root = [0.0631, (spacing / 2.0) as f32, 0.2041];
    sim.state
        .fibers
        .add_straight(root, [0.0, 1.0, 0.0], length, n, mat)
        .unwrap();
    let dt = 0.5 * dx / u;
    let steps = (0.12 / (u * dt)).round() as usize;
    let fluid_mass = RHO * lx * SPAN * lz;
    let (mut sum, mut count) = (0.0, 0);
    for s in 0..steps {
        sim.step(dt as f32).unwrap();
        if s >= steps * 3 / 4 {
            let f = &sim.state.fibers;
            let vz = f.vel.iter().map(|v| v[2] as f64).sum::<f64>() / f.vel.len() as f64;
            let mean = sim.diagnostics.momentum[2] / fluid_mass;
            sum += mean - vz;
            count += 1;
        }
    }
    sum / count as f64 / u
}

/// Settle at `re` on dx and dx/2 in a box `lx` wide; the bounds on each speed over the law's and
/// on their ratio.
fn check_two_way(re: f64, lx: f64, coarse_bound: f64, fine_bound: f64, ratio_bound: f64) {
    let (coarse, fine) = (settle_two_way(re, 0.01, lx), settle_two_way(re, 0.005, lx));
    eprintln!("Re_d {re}: two-way terminal speed / law's {coarse:.4} (dx) {fine:.4} (dx/2)");
    assert!((coarse - 1.0).abs() < coarse_bound, "Re {re}: {coarse}");
    assert!((fine - 1.0).abs() < fine_bound, "Re {re}: {fine}");
    assert!((fine / coarse - 1.0).abs() < ratio_bound, "Re {re}: {fine} vs {coarse}");
}

#[test]
fn a_rod_settles_two_way_at_the_laws_terminal_speed_at_two_resolutions() {
    for re in [10.0, 1000.0] {
        check_two_way(re, 0.12, 0.05, 0.05, 0.05);
    }
}

#[test]
fn a_rod_settles_two_way_in_creeping_flow_at_the_laws_terminal_speed_at_two_resolutions() {
    check_two_way(0.1, 0.24, 0.05, 0.05, 0.05);
}
