//! Unsteady velocity boundaries: the Arnold–Beltrami–Childress flow (A = B = C = 1, ν = 0.1), an
//! exact Navier–Stokes solution decaying as exp(−ν t), in a closed box [0, π]³ shifted by
//! 0.5 m along each axis from the periodic cell, so that every face carries inflow, outflow and
//! shear that change over the face. The exact velocity is imposed on all six faces by a function
//! of position and time evaluated before every substep; nothing is periodic. Each face's normal
//! component depends only on the in-plane coordinates, so the net flux of the box is zero and the
//! closed box is accepted.
//!
//! The error is the root-mean-square deviation of the face velocities from the exact field after
//! 1 s (10% decay of the amplitude), relative to the peak speed (3 m/s), at a fixed CFL number of
//! 0.5 with Crank–Nicolson viscosity. It must fall at order ≥ 1.5 with the resolution: 12³ → 24³
//! by default, 24³ → 48³ in the ignored long check
//! (`cargo test --release -p fiberflow-core --test unsteady_boundaries -- --ignored`).
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::grid::{Face, GridDims};
use fiberflow_core::scenes::{beltrami_velocity, BELTRAMI_NU};
use fiberflow_core::{SimParams, Simulation};

const PEAK: f64 = 3.0;
const SHIFT: f32 = 0.5;
const T_END: f64 = 1.0;

fn exact(a: usize, x: [f32; 3], t: f64) -> f32 {
    beltrami_velocity(a, [x[0] + SHIFT, x[1] + SHIFT, x[2] + SHIFT], t)
}

/// rms error relative to the peak speed on an n³ grid at T_END.
fn driven_box_error(n: usize) -> f64 {
    let dx = std::f64::consts::PI / n as f64;
    let mut p = SimParams::new(GridDims::new(n, n, n, dx as f32));
    p.fluid.density = 1.0;
    p.fluid.viscosity = BELTRAMI_NU as f32;
    p.fluid.pressure.tolerance = 1e-7;
    p.fluid.viscous_time = ViscousTimeScheme::CrankNicolson;
    let mut sim = Simulation::new(p).unwrap();
    sim.state.fluid.vel.fill_with(|a, x| exact(a, x, 0.0));
    for f in Face::ALL {
        let drive = |pts: &[[f32; 3]], t: f64| Ok(pts.iter().map(|x| [0, 1, 2].map(|a| exact(a, *x, t))).collect());
        sim.set_boundary_velocity_fn(f, Box::new(drive)).unwrap();
    }
    let steps = (T_END / (0.5 * dx / PEAK)).ceil() as usize;
    let dt = (T_END / steps as f64) as f32;
    for _ in 0..steps {
        sim.step(dt).unwrap();
    }
    let t = sim.state.time;
    let vel = &sim.state.fluid.vel;
    let dims = vel.dims;
    let (mut sq, mut count) = (0.0f64, 0usize);
    for a in 0..3 {
        let s = dims.face_shape(a);
        for k in 0..s[2] {
            for j in 0..s[1] {
                for i in 0..s[0] {
                    let v = vel.c[a][dims.face(a, i, j, k)];
                    let e = (v - exact(a, dims.face_pos(a, i, j, k), t)) as f64;
                    sq += e * e;
                    count += 1;
                }
            }
        }
    }
    let rms = (sq / count as f64).sqrt() / PEAK;
    println!("driven Beltrami box {n}³: rms {:.4}% of the peak", 100.0 * rms);
    rms
}

fn order(coarse: usize) -> f64 {
    let (ec, ef) = (driven_box_error(coarse), driven_box_error(2 * coarse));
    let order = (ec / ef).log2();
    println!("{coarse}³ → {}³: observed order {order:.2}", 2 * coarse);
    order
}

#[test]
fn an_exact_flow_imposed_on_all_six_faces_converges_at_order_one_and_a_half() {
    let o = order(12);
    assert!(o >= 1.5, "observed order {o:.2}");
}

#[test]
#[ignore = "about a minute in release; run with --ignored"]
fn an_exact_flow_imposed_on_all_six_faces_converges_at_order_one_and_a_half_to_48_cubed() {
    let o = order(24);
    assert!(o >= 1.5, "observed order {o:.2}");
}
