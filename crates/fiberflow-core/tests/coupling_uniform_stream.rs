//! A fixed fiber across a uniform stream, two-way coupled: the drag the fluid exerts on it must be
//! the cylinder law's at the stream's speed, whatever the grid.
//!
//! An infinite cylinder (a fiber spanning a periodic width, every particle pinned, radius 0.5 mm,
//! one tenth of the coarse cell) in a uniform inflow U = 0.1 m/s (outflow downstream, periodic
//! across), at Re_d = U·d/ν = 1, 100 and 1000: the mean drag over the last quarter of 0.12 m of
//! travel, against ½ρ C_n(Re_d) d U² per unit length with White's C_n = 1 + 10 Re^(−2/3).
//! With the self-induced velocity added back (`coupling::self_induced`) the drag is within 5% of
//! the law at dx and dx/2, and the two within 5% of each other. Without it the fluid the fiber
//! has slowed is what it feels: the drag falls short, more so on the finer grid, and both bounds
//! are missed at Re_d = 1 (measured: −21% and −27%).

mod common;
use fiberflow_core::coupling::DragLaw;
use fiberflow_core::fibers::{FiberMaterial, StretchStiffness};
use fiberflow_core::grid::{Boundary, Face, GridDims, InflowProfile};
use fiberflow_core::{SimParams, Simulation};

const RHO: f64 = 1000.0;
const U: f64 = 0.1;
const A: f64 = 5e-4;
/// The periodic width the fiber spans (m).
const SPAN: f64 = 0.08;

/// Measured drag over the law's drag, for a stream at `re` on a grid of spacing `dx`.
fn drag_over_law(re: f64, dx: f64, undisturbed: bool) -> f64 {
    let d = 2.0 * A;
    let nu = U * d / re;
    let cells = |len: f64| (len / dx).round() as usize;
    let mut p = SimParams::new(GridDims::new(cells(0.24), cells(SPAN), cells(0.12), dx as f32));
    let mut bc = common::periodic_all();
    let inflow = Boundary::Inflow {
        speed: U as f32,
        profile: InflowProfile::Uniform,
    };
    bc.set(Face::XMin, inflow);
    bc.set(Face::XMax, Boundary::Outflow);
    p.boundaries = bc;
    p.fluid.density = RHO as f32;
    p.fluid.viscosity = nu as f32;
    p.blowup_factor = 0.0;
    p.fibers.penalty_stiffness = 0.0;
    p.coupling.undisturbed_velocity = undisturbed;
    let mut sim = Simulation::new(p).unwrap();
    sim.state
        .fluid
        .vel
        .fill_with(|a, _| if a == 0 { U as f32 } else { 0.0 });
    // Particles every half cell; the two ends sit half a spacing from the periodic seam.
    let n = (2.0 * SPAN / dx).round() as usize;
    let spacing = SPAN / n as f64;
    let mat = FiberMaterial {
        linear_density: 1.0,
        radius: A as f32,
        stretch: StretchStiffness::AxialRigidity(1e3),
        bending_stiffness: 0.0,
        drag: DragLaw::Cylinder {
            normal_cd: None,
            tangential_cd: None,
        },
        ..Default::default()
    };
    let length = ((n - 1) as f64 * spacing) as f32;
    let root = [0.063, (spacing / 2.0) as f32, 0.0641];
    let f = sim
        .state
        .fibers
        .add_straight(root, [0.0, 1.0, 0.0], length, n, mat)
        .unwrap();
    for i in 0..n {
        sim.state.fibers.pin(f, i).unwrap();
    }
    let dt = 0.5 * dx / U;
    let steps = (0.12 / (U * dt)).round() as usize;
    let (mut sum, mut count) = (0.0, 0);
    for s in 0..steps {
        sim.step(dt as f32).unwrap();
        if s >= steps * 3 / 4 {
            sum += sim.diagnostics.coupling.impulse_on_fibers[0] / dt;
            count += 1;
        }
    }
    let white = 1.0 + 10.0 * re.powf(-2.0 / 3.0);
    let law = 0.5 * RHO * white * d * U * U * length as f64;
    sum / count as f64 / law
}

#[test]
fn drag_on_a_fixed_fiber_in_a_stream_is_the_laws_at_two_resolutions() {
    let (dx, fine) = (0.01, 0.005);
    let mut worst_plain = (0.0f64, 0.0f64);
    for re in [1.0, 100.0, 1000.0] {
        let (coarse_c, fine_c) = (drag_over_law(re, dx, true), drag_over_law(re, fine, true));
        let (coarse_p, fine_p) = (drag_over_law(re, dx, false), drag_over_law(re, fine, false));
        eprintln!(
            "Re_d {re}: drag/law corrected {coarse_c:.4} (dx) {fine_c:.4} (dx/2); uncorrected {coarse_p:.4} {fine_p:.4}"
        );
        for r in [coarse_c, fine_c] {
            assert!((r - 1.0).abs() < 0.05, "Re {re}: drag/law {r}");
        }
        assert!(
            (fine_c / coarse_c - 1.0).abs() < 0.05,
            "Re {re}: {fine_c} vs {coarse_c}"
        );
        // Uncorrected: short of the law, by more on the finer grid.
        assert!(fine_p < coarse_p && coarse_p < 1.0, "Re {re}: {coarse_p}, {fine_p}");
        assert!((fine_p - 1.0).abs() > (fine_c - 1.0).abs(), "Re {re}");
        worst_plain.0 = worst_plain.0.max((1.0 - fine_p).abs());
        worst_plain.1 = worst_plain.1.max((fine_p / coarse_p - 1.0).abs());
    }
    // Both bounds fail without the correction.
    assert!(worst_plain.0 > 0.05 && worst_plain.1 > 0.05, "{worst_plain:?}");
}
