//! Lagrangian benchmark: the 64³ smoke-plume scene with 256 fibers × 32 particles (a 16 × 16
//! carpet of clamped strands rising from the floor) and 100 000 tracers. Prints the median ms
//! per stage, µs per fiber particle for fibers + coupling (`fiber_forces` + `coupling` +
//! `fiber_integrate`), µs per tracer, and the full step against the fluid-only step of the same
//! scene, for both kernels (trilinear, Peskin 4-point) with the implicit fiber integrator (the
//! explicit one would need hundreds of substeps at this dt; its limit is printed), and the
//! coupling stage's µs per particle for the trilinear constant law against the cylinder law with
//! the shared fluid mass and the undisturbed-velocity correction. The coupling stage is also timed
//! alone, called repeatedly on the state after the warm-up (the minimum over many calls: on a
//! shared machine the least disturbed estimate), and the fibers + coupling cost per particle of
//! each law is printed against the constant law's.
//!
//! Run: `cargo bench -p fiberflow-core --bench lagrangian` (optionally `-- 32` to pick the size;
//! `-- 32 cylinder-only` runs the cylinder law's coupling stage alone 3000 times, for a profiler).
use fiberflow_core::coupling::{DragLaw, Kernel};
use fiberflow_core::fibers::{FiberIntegrator, FiberMaterial};
use fiberflow_core::scenes::{smoke_plume, smoke_plume_dt};
use fiberflow_core::{SimParams, Simulation};

/// `(median, min)`: on a shared machine the minimum is the better estimate of the unloaded time.
fn median(mut v: Vec<f64>) -> Stat {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    (v[v.len() / 2], v[0])
}

fn scene(
    n: usize,
    kernel: Kernel,
    drag: DragLaw,
    shared: bool,
    integrator: FiberIntegrator,
    with_lagrangian: bool,
) -> Simulation {
    let mut p: SimParams = smoke_plume(n);
    p.coupling.shared_fluid_mass = shared;
    p.fibers.gravity = [0.0, -9.81, 0.0];
    p.fibers.integrator = integrator;
    if with_lagrangian {
        p.tracers.count = 100_000;
    }
    let mut sim = Simulation::new(p).unwrap();
    if with_lagrangian {
        let mat = FiberMaterial {
            kernel,
            drag,
            ..Default::default()
        };
        sim.state
            .fibers
            .add_strand_grid(
                [0.2, 0.02, 0.2],
                [1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0],
                [16, 16],
                0.6 / 15.0,
                [0.05, 1.0, 0.0],
                0.25,
                32,
                mat,
                true,
            )
            .unwrap();
    }
    sim
}

/// `(median, min)` in ms.
type Stat = (f64, f64);

fn measure(sim: &mut Simulation, dt: f32, warm: usize, steps: usize) -> (Stat, Vec<(&'static str, Stat)>) {
    for _ in 0..warm {
        sim.step(dt).unwrap();
    }
    let mut total = Vec::new();
    let mut stages: Vec<(&'static str, Vec<f64>)> = Vec::new();
    for _ in 0..steps {
        let t0 = std::time::Instant::now();
        sim.step(dt).unwrap();
        total.push(t0.elapsed().as_secs_f64() * 1e3);
        for (name, s) in &sim.timers.last {
            match stages.iter_mut().find(|(n, _)| n == name) {
                Some(e) => e.1.push(s * 1e3),
                None => stages.push((name, vec![s * 1e3])),
            }
        }
    }
    (median(total), stages.into_iter().map(|(n, v)| (n, median(v))).collect())
}

/// The explicit integrator's limit `2/ω_max`, `ω_max² = 4k/m + 16·EI/(ℓ³m)`, for the bench fiber.
fn explicit_limit(sim: &Simulation) -> f32 {
    let f = &sim.state.fibers;
    let (mat, l) = (&f.materials[0], f.rest_length[0]);
    let m = mat.linear_density * l;
    let w2 = 4.0 * mat.spring_constant(l) / m + 16.0 * mat.bending_stiffness / (l * l * l * m);
    2.0 / w2.sqrt()
}

/// The coupling stage alone, `reps` times on the current state: `(median, min)` in ms.
fn coupling_alone(sim: &mut Simulation, dt: f32, reps: usize) -> Stat {
    let Simulation {
        params,
        state,
        geometry,
        workspace,
        ..
    } = sim;
    let periodic = geometry.bc.periodic_axes();
    let (rho, nu) = (params.fluid.density, params.fluid.viscosity);
    let mut force = state.fluid.force.clone();
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = std::time::Instant::now();
        fiberflow_core::coupling::couple(
            &state.fibers,
            &mut workspace.fibers,
            &state.fluid.vel,
            &mut force,
            &geometry.masks,
            &params.coupling,
            periodic,
            rho,
            nu,
            dt,
        );
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    median(times)
}

fn main() {
    let n: usize = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(64);
    let dt = smoke_plume_dt(n);
    println!("threads: {}", rayon::current_num_threads());
    let mut fluid_only = scene(
        n,
        Kernel::Trilinear,
        DragLaw::SlenderBody,
        false,
        FiberIntegrator::ImplicitEuler,
        false,
    );
    let (fluid_ms, _) = measure(&mut fluid_only, dt, 5, 15);
    println!(
        "\n== smoke plume {n}³, fluid only: full step median {:.2} ms (min {:.2}) ==",
        fluid_ms.0, fluid_ms.1
    );
    let cylinder = DragLaw::Cylinder {
        normal_cd: None,
        tangential_cd: None,
    };
    let imp = FiberIntegrator::ImplicitEuler;
    if std::env::args().any(|a| a == "cylinder-only") {
        // For a profiler: the cylinder law's coupling stage alone, 3000 times.
        let mut sim = scene(n, Kernel::Trilinear, cylinder, true, imp, true);
        measure(&mut sim, dt, 5, 1);
        let (med, min) = coupling_alone(&mut sim, dt, 3000);
        let particles = sim.state.fibers.particle_count() as f64;
        println!(
            "cylinder coupling alone: median {:.3} µs per particle, min {:.3}",
            med * 1e3 / particles,
            min * 1e3 / particles
        );
        return;
    }
    let mut constant_cost: Option<(f64, f64)> = None;
    for (kernel, drag, shared, integrator) in [
        (Kernel::Trilinear, DragLaw::SlenderBody, false, imp),
        (Kernel::Peskin4, DragLaw::SlenderBody, false, imp),
        (Kernel::Trilinear, DragLaw::Constant { c: 1e-3 }, false, imp),
        (Kernel::Trilinear, cylinder, true, imp),
    ] {
        let mut sim = scene(n, kernel, drag, shared, integrator, true);
        let particles = sim.state.fibers.particle_count() as f64;
        let (full, stages) = measure(&mut sim, dt, 5, 15);
        let get = |name: &str| stages.iter().find(|s| s.0 == name).map_or((0.0, 0.0), |s| s.1);
        println!(
            "\n== {n}³ + {} fibers × 32 particles ({particles} particles) + {} tracers; {kernel:?}, {drag:?}, \
             shared fluid mass {shared}, {integrator:?} ==",
            sim.state.fibers.fiber_count(),
            sim.state.tracers.len()
        );
        println!(
            "full step           median {:>9.2} ms (min {:>9.2})  ratio to fluid-only: median {:.2}×, min {:.2}×",
            full.0,
            full.1,
            full.0 / fluid_ms.0,
            full.1 / fluid_ms.1
        );
        for (name, ms) in &stages {
            println!("  {name:<17} median {:>9.3} ms (min {:>9.3})", ms.0, ms.1);
        }
        let (a, b, c, t) = (
            get("fiber_forces"),
            get("coupling"),
            get("fiber_integrate"),
            get("tracers"),
        );
        println!(
            "fibers + coupling   {:.3} µs per fiber particle per step, min {:.3} (target ≤ 0.5)",
            (a.0 + b.0 + c.0) * 1e3 / particles,
            (a.1 + b.1 + c.1) * 1e3 / particles
        );
        println!(
            "coupling            {:.3} µs per fiber particle per step, min {:.3}",
            b.0 * 1e3 / particles,
            b.1 * 1e3 / particles
        );
        let alone = coupling_alone(&mut sim, dt, 200);
        // Fibers + coupling per particle with the coupling stage's least disturbed time.
        let cost = (a.1 + alone.1 + c.1) * 1e3 / particles;
        let alone_us = alone.1 * 1e3 / particles;
        if matches!(drag, DragLaw::Constant { .. }) {
            constant_cost = Some((cost, alone_us));
        }
        let against = constant_cost.map_or(String::new(), |(k, ka)| {
            format!(
                " ({:.2}× the constant law's; coupling alone {:.2}×)",
                cost / k,
                alone_us / ka
            )
        });
        println!(
            "coupling alone      median {:.3} µs per particle, min {alone_us:.3}; fibers + coupling with it \
             {cost:.3}{against}",
            alone.0 * 1e3 / particles
        );
        let nt = sim.state.tracers.len() as f64;
        println!(
            "tracers             {:.4} µs per tracer per step, min {:.4} (target ≤ 0.05)",
            t.0 * 1e3 / nt,
            t.1 * 1e3 / nt
        );
        println!("max fiber strain    {:.2e}", sim.state.fibers.max_strain());
        let lim = explicit_limit(&sim);
        println!(
            "explicit (symplectic) limit for this fiber: dt < {lim:.2e} s, i.e. {} substeps per fluid step",
            (dt / lim).ceil()
        );
    }
}
