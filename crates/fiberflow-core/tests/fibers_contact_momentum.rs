//! Momentum and energy of fiber–fiber contact: two free fibers collide in vacuum (no fluid, no
//! gravity, no walls). The contact stage changes the total momentum by less than 1e-6 relative at every
//! step (the whole run, integrator included, by less than 1e-5); the impact is inelastic. With the
//! implicit response, contacts never add energy: the total mechanical energy (kinetic + elastic)
//! never exceeds its initial value, for the default (soft) fibers and for fibers 10⁴× stiffer in
//! bending and 100× in stretch. The projection response, by contrast, stores elastic energy in
//! stiff modes (ω·dt ≫ 1) that shrinks with dt (the limit stated in `fibers::contact`).
mod common;

use common::contact::{contact_params, OPEN};
use fiberflow_core::fibers::contact::{resolve, ContactParams, ContactResponse, ContactWorkspace};
use fiberflow_core::fibers::elastic::elastic_energy;
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::{FiberMaterial, FiberSet, FiberWorkspace, StretchStiffness};

fn kinetic(f: &FiberSet) -> f64 {
    f.vel
        .iter()
        .zip(&f.mass)
        .map(|(v, &m)| 0.5 * m as f64 * v.iter().map(|&x| (x as f64).powi(2)).sum::<f64>())
        .sum()
}

fn energy(f: &FiberSet) -> f64 {
    let elastic: f64 = (0..f.fiber_count())
        .map(|k| {
            let r = f.fiber_range(k);
            elastic_energy(&f.pos[r.clone()], &f.rest_length[r], &f.materials[k], f.is_closed(k))
        })
        .sum();
    kinetic(f) + elastic
}

struct Run {
    /// Initial and final kinetic energy, the initial and the largest total (kinetic + elastic)
    /// energy seen, and the largest relative rise of the kinetic energy across the contact stage.
    ke0: f64,
    e0: f64,
    e_max: f64,
    ke_end: f64,
    ke_rise: f64,
}

/// Fiber stiffness of a run: the default material or a stiff one.
#[derive(Clone, Copy, Debug)]
enum Stiffness {
    Soft,
    Stiff,
}

fn collide(dt: f32, stiffness: Stiffness, response: ContactResponse) -> Run {
    // Dense fibers (μ = 2.5e-3 and 1e-3 kg/m), so that the momentum is large against the f32
    // round-off of the elastic forces.
    let base = FiberMaterial::default();
    let mat = match stiffness {
        Stiffness::Soft => FiberMaterial {
            linear_density: 2.5e-3,
            ..base
        },
        Stiffness::Stiff => FiberMaterial {
            linear_density: 2.5e-3,
            bending_stiffness: 1e-2,
            stretch: StretchStiffness::AxialRigidity(5e3),
            ..base
        },
    };
    let light = FiberMaterial {
        linear_density: 1.0e-3,
        ..mat.clone()
    };
    let mut fibers = FiberSet::new();
    // A along y, B along z crossing it off-centre, B flying at A with 0.4 m/s along −x and A
    // drifting sideways, so the impact both translates and turns them.
    fibers
        .add_straight([0.5, 0.45, 0.5], [0.0, 1.0, 0.0], 0.1, 21, mat)
        .unwrap();
    fibers
        .add_straight([0.505, 0.47, 0.46], [0.0, 0.0, 1.0], 0.08, 17, light)
        .unwrap();
    fibers.set_fiber_velocity(0, [0.0, 0.0, 0.05]);
    fibers.set_fiber_velocity(1, [-0.4, 0.0, 0.0]);
    let params = contact_params(
        [0.0; 3],
        ContactParams {
            response,
            ..Default::default()
        },
    );
    let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
    let p0 = fibers.momentum();
    let scale = p0.iter().map(|x| x * x).sum::<f64>().sqrt();
    let ke0 = kinetic(&fibers);
    let mut run = Run {
        ke0,
        e0: energy(&fibers),
        e_max: energy(&fibers),
        ke_end: ke0,
        ke_rise: 0.0,
    };
    let mut touched = 0;
    for s in 0..(0.1 / dt).round() as usize {
        step_uncoupled(&mut fibers, &mut ws, &params, &OPEN, s as f64 * dt as f64, dt).unwrap();
        let (before, ke_before) = (fibers.momentum(), kinetic(&fibers));
        touched += resolve(&mut fibers, &ws, &params, &OPEN, dt, &mut cws).contacts;
        let p = fibers.momentum();
        let rel = |q: [f64; 3]| (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>().sqrt() / scale;
        // The contact stage's impulses are equal and opposite: its change is round-off.
        assert!(
            rel(before) < 1e-6,
            "dt {dt}, step {s}: contact changed momentum by {:.2e}",
            rel(before)
        );
        // Over the run, the integrator's f32 round-off of the impact's large elastic forces adds
        // up to ~1e-6 (measured 1.0e-6 at dt = 1 ms).
        assert!(
            rel(p0) < 1e-5,
            "dt {dt}, step {s}: momentum drifted by {:.2e} relative",
            rel(p0)
        );
        let ke = kinetic(&fibers);
        run.ke_rise = run.ke_rise.max(ke / ke_before - 1.0);
        run.e_max = run.e_max.max(energy(&fibers));
        run.ke_end = ke;
    }
    assert!(touched > 0, "the fibers never touched");
    eprintln!(
        "{stiffness:?} {response:?} dt {dt}: e_max/e0 {:.6} ke_end/ke0 {:.4} ke_rise {:.2e}",
        run.e_max / run.e0,
        run.ke_end / run.ke0,
        run.ke_rise
    );
    run
}

#[test]
fn colliding_fibers_conserve_momentum_and_lose_their_approach_speed() {
    for stiffness in [Stiffness::Soft, Stiffness::Stiff] {
        for dt in [1e-3, 1e-4] {
            let r = collide(dt, stiffness, ContactResponse::Implicit);
            assert!(
                r.ke_end < 0.97 * r.ke0,
                "{stiffness:?} dt {dt}: {:.4e} of {:.4e} J left",
                r.ke_end,
                r.ke0
            );
        }
    }
}

#[test]
fn contacts_never_add_energy_to_soft_or_stiff_fibers() {
    for stiffness in [Stiffness::Soft, Stiffness::Stiff] {
        for dt in [1e-3, 1e-4] {
            let r = collide(dt, stiffness, ContactResponse::Implicit);
            assert!(
                r.e_max <= r.e0 * (1.0 + 1e-3),
                "{stiffness:?} dt {dt}: energy rose to {:.4}× its initial value",
                r.e_max / r.e0
            );
        }
    }
}

#[test]
fn projection_response_stores_elastic_energy_that_shrinks_with_the_time_step() {
    // Moving the contact particles without the fiber's stiffness stores elastic energy that the
    // implicit integrator then dissipates; it scales like (ω·dt)².
    let coarse = collide(1e-3, Stiffness::Soft, ContactResponse::Projection);
    let fine = collide(1e-4, Stiffness::Soft, ContactResponse::Projection);
    let excess = |r: &Run| r.e_max / r.e0 - 1.0;
    assert!(excess(&coarse) > 1.0, "{}", excess(&coarse));
    assert!(excess(&coarse) < 100.0, "{}", excess(&coarse));
    assert!(
        excess(&fine) < 0.02 * excess(&coarse),
        "{} vs {}",
        excess(&fine),
        excess(&coarse)
    );
    for r in [coarse, fine] {
        assert!(
            r.ke_rise < 1e-6,
            "the projection raised the kinetic energy by {:.2e}",
            r.ke_rise
        );
    }
}
