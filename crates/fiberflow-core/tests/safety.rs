//! Safety: the Foster–Metaxas explicit advection refuses a dt above its CFL limit; CFL-adaptive
//! substepping keeps every substep under `max_cfl`; a blow-up is reported naming stage and step.
use fiberflow_core::fluid::AdvectionScheme;
use fiberflow_core::grid::{Boundary, Face, GridDims};
use fiberflow_core::{SimError, SimParams, Simulation};

fn channel(scheme: AdvectionScheme) -> Simulation {
    let mut p = SimParams::new(GridDims::new(16, 8, 8, 0.1));
    p.boundaries.set(
        Face::XMin,
        Boundary::Inflow {
            speed: 1.0,
            profile: Default::default(),
        },
    );
    p.boundaries.set(Face::XMax, Boundary::Outflow);
    p.fluid.advection = scheme;
    p.fluid.viscosity = 1e-4;
    Simulation::new(p).unwrap()
}

#[test]
fn foster_metaxas_refuses_dt_above_cfl_limit() {
    let mut sim = channel(AdvectionScheme::FosterMetaxas);
    sim.step(0.02).unwrap(); // establishes |u| ≈ 1 m/s
    for _ in 0..5 {
        sim.step(0.05).unwrap(); // CFL ≈ 0.5 is accepted
    }
    match sim.step(0.5) {
        Err(SimError::UnstableTimeStep(m)) => assert!(m.contains("CFL"), "{m}"),
        other => panic!("expected a CFL error, got {other:?}"),
    }
}

#[test]
fn substepping_keeps_each_substep_under_max_cfl() {
    let mut sim = channel(AdvectionScheme::FosterMetaxas);
    sim.params.max_cfl = 0.5;
    sim.step(0.05).unwrap();
    let d = sim.step(0.4).unwrap(); // CFL ≈ 4 → ≥ 8 substeps, each ≤ 0.5
    assert!(d.substeps >= 8, "substeps {}", d.substeps);
    assert!(d.cfl <= 0.5 + 1e-3, "cfl {}", d.cfl);
    assert!((sim.state.time - 0.45).abs() < 1e-5);
}

#[test]
fn blow_up_is_reported_with_stage_and_step() {
    let mut sim = channel(AdvectionScheme::SemiLagrangian);
    sim.params.blowup_speed = 0.5; // the 1 m/s inflow now counts as a blow-up
    let e = sim.step(0.01).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("stage") && msg.contains("step 0"), "{msg}");
}
