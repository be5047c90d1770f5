//! Drag reduction by reconfiguration: a clamped flexible fiber bent by a uniform stream.
//!
//! A fiber of length L, diameter d and bending stiffness EI clamped across a uniform stream U
//! bends toward the flow and its drag grows slower than U². With a normal-only drag
//! ½ρC_n d |u_n|u_n (independence principle, constant C_n) the drag at large Cauchy numbers
//! Ca = ρC_n d U² L³/(2EI) scales as F ∝ U^(4/3), a Vogel exponent of −2/3 (Alben, Shelley & Zhang
//! 2002, *Nature* 420; Gosselin & de Langre 2010, *J. Fluid Mech.* 650, eq. 3.7 and fig. 5):
//! over Ca ≈ 100 to 2400 the log–log slope of the steady drag is within 0.1 of 4/3, where a rigid
//! fiber's would be 2. One-way coupled (the stream is prescribed and feels nothing), the cylinder
//! law with C_n = 1.2 and no skin friction, the implicit integrator, steady state after ~20
//! relaxation times.

mod common;
use fiberflow_core::coupling::{CouplingMode, DragLaw};
use fiberflow_core::fibers::{FiberMaterial, StretchStiffness};
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::GridDims;
use fiberflow_core::{SimParams, Simulation};

const RHO: f32 = 1000.0;
const CN: f32 = 1.2;
const A: f32 = 5e-4;
const LEN: f32 = 0.1;
const EI: f32 = 1e-6;

/// Steady drag (N) along the stream and the Cauchy number at speed `u`.
fn steady_drag(u: f32) -> (f64, f64) {
    let mut p = SimParams::new(GridDims::new(16, 16, 16, 0.0125));
    p.boundaries = common::periodic_all();
    p.fluid.density = RHO;
    p.fluid.viscosity = 0.0;
    p.fluid.advection = AdvectionScheme::None;
    p.coupling.mode = CouplingMode::OneWay;
    p.fibers.penalty_stiffness = 0.0;
    p.blowup_factor = 0.0;
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.fill_with(|a, _| if a == 0 { u } else { 0.0 });
    let mat = FiberMaterial {
        linear_density: RHO * std::f32::consts::PI * A * A,
        radius: A,
        stretch: StretchStiffness::AxialRigidity(1e3),
        bending_stiffness: EI,
        drag: DragLaw::Cylinder {
            normal_cd: Some(CN),
            tangential_cd: Some(0.0),
        },
        ..Default::default()
    };
    let f = sim
        .state
        .fibers
        .add_straight([0.05, 0.1, 0.05], [0.0, 0.0, 1.0], LEN, 41, mat)
        .unwrap();
    sim.state.fibers.clamp_root(f).unwrap();
    let dt = 2e-3;
    let mut drag = Vec::new();
    for _ in 0..1500 {
        sim.step(dt).unwrap();
        drag.push(sim.diagnostics.coupling.impulse_on_fibers[0] / dt as f64);
    }
    let last = drag[drag.len() - 100..].iter().sum::<f64>() / 100.0;
    let earlier = drag[drag.len() - 400..drag.len() - 300].iter().sum::<f64>() / 100.0;
    assert!(
        (last / earlier - 1.0).abs() < 1e-3,
        "U {u}: not steady ({earlier} → {last})"
    );
    let ca = (RHO * CN * 2.0 * A * u * u * LEN.powi(3) / (2.0 * EI)) as f64;
    (last, ca)
}

#[test]
fn drag_of_a_reconfiguring_fiber_grows_as_u_to_the_four_thirds() {
    let speeds = [0.4f32, 0.7, 1.2, 2.0];
    let pts: Vec<(f64, f64)> = speeds
        .iter()
        .map(|&u| {
            let (f, ca) = steady_drag(u);
            let rigid = 0.5 * (RHO * CN * 2.0 * A * LEN) as f64 * (u as f64).powi(2);
            eprintln!("U {u} m/s: Ca {ca:.0}, drag {f:.4e} N, drag / rigid {:.3}", f / rigid);
            ((u as f64).ln(), f.ln())
        })
        .collect();
    // Least-squares slope of ln F against ln U.
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    eprintln!("log–log slope of F(U): {slope:.3} (4/3 = 1.333)");
    assert!((slope - 4.0 / 3.0).abs() < 0.1, "slope {slope}");
}
