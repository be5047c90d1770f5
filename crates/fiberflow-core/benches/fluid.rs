//! Full fluid step benchmark: the smoke-plume scene (inflow source at the bottom, outflow at the
//! top, a sphere obstacle, body force) at 32³, 64³ and 128³. Prints median ms per step and per
//! stage, MGPCG iterations and ms per iteration, bytes per cell, the ratio of one MGPCG iteration to
//! the memory-bandwidth floor, and the relaxation solver's iterations at the same tolerance.
//!
//! Then every advection scheme (and the backward-Euler viscosity) on the same plume, the stages
//! run alternately within one process: median full step and advection stage per scheme.
//!
//! Then the default advection's cost split on one thread: the face-centre velocity, the RK2
//! backtrace, the trilinear or clamped-cubic sample at the departure point, one face at a time
//! and eight at a time, in ns per face.
//!
//! Then the periodic box (the Arnold–Beltrami–Childress flow, every axis periodic, CFL 0.5), the
//! default, trilinear and MacCormack advection alternating: median full step and advection stage.
//!
//! Run: `cargo bench -p fiberflow-core --bench fluid` (optionally `-- 32 64` to pick sizes;
//! `-- advection 64` runs only the two alternating scheme comparisons, plume and periodic box,
//! without the flux-form and explicit schemes).
use fiberflow_core::fluid::advect::semi_lagrangian::backtrace_from;
use fiberflow_core::fluid::crank_nicolson::ViscousTimeScheme;
use fiberflow_core::fluid::{AdvectionScheme, PressureSolver};
use fiberflow_core::grid::interp::{FaceRow, Interp};
use fiberflow_core::grid::{face_velocity_row, sample_cubic, MacVelocity, VelocitySampler};
use fiberflow_core::scenes::{beltrami_flow, beltrami_velocity, smoke_plume, smoke_plume_dt};
use fiberflow_core::Simulation;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() { vec![32, 64, 128] } else { sizes };
    if std::env::args().any(|a| a == "advection") {
        for n in sizes {
            schemes(n, smoke_plume_dt(n), true);
            periodic_box(n);
        }
        return;
    }
    // Floor: ≈120 bytes moved per cell per MGPCG iteration at ≈11 GB/s sustained.
    const BYTES_PER_ITER: f64 = 120.0;
    const BANDWIDTH: f64 = 11e9;
    println!("threads: {}", rayon::current_num_threads());
    for n in sizes {
        let mut sim = Simulation::new(smoke_plume(n)).unwrap();
        let dt = smoke_plume_dt(n);
        let warm = if n >= 128 { 5 } else { 10 };
        let measured = if n >= 128 { 7 } else { 21 };
        for _ in 0..warm {
            sim.step(dt).unwrap();
        }
        let mut total = Vec::new();
        let mut stages: Vec<(&'static str, Vec<f64>)> = Vec::new();
        let mut iters = Vec::new();
        let mut visc_iters = Vec::new();
        let mut targets = Vec::new();
        let mut ms_per_iter = Vec::new();
        for _ in 0..measured {
            let t0 = std::time::Instant::now();
            let d = sim.step(dt).unwrap().clone();
            total.push(t0.elapsed().as_secs_f64() * 1e3);
            for (name, s) in &sim.timers.last {
                match stages.iter_mut().find(|(n, _)| n == name) {
                    Some(e) => e.1.push(s * 1e3),
                    None => stages.push((name, vec![s * 1e3])),
                }
            }
            iters.push(d.pressure.iterations as f64);
            visc_iters.push(d.viscosity_iterations as f64);
            targets.push(d.pressure.target);
            if d.pressure.iterations > 0 {
                ms_per_iter.push(sim.timers.get("pressure") * 1e3 / d.pressure.iterations as f64);
            }
        }
        let cells = (n * n * n) as f64;
        println!("\n== smoke plume {n}³ ({} cells), dt = {dt:.4} s ==", n * n * n);
        println!("full step           median {:>9.2} ms", median(total));
        for (name, v) in stages {
            println!("  {name:<17} median {:>9.3} ms", median(v));
        }
        let mpi = if ms_per_iter.is_empty() {
            f64::NAN
        } else {
            median(ms_per_iter)
        };
        let floor_ms = BYTES_PER_ITER * cells / BANDWIDTH * 1e3;
        println!(
            "MGPCG iterations    median {:>9.1} (tol {:.0e} requested, {:.1e} applied: the f32 round-off floor \
             of ∇·u*; warm start)",
            median(iters),
            sim.params.fluid.pressure.tolerance,
            median(targets)
        );
        println!(
            "viscosity its       median {:>9.1} (CG iterations or Jacobi sweeps, three components)",
            median(visc_iters)
        );
        println!(
            "MGPCG ms/iteration  median {:>9.3} ms  (floor {floor_ms:.2} ms, ratio {:.2})",
            mpi,
            mpi / floor_ms
        );
        // The same solver from the same state, made to reach the requested tolerance itself.
        {
            let mut strict = Simulation::new(smoke_plume(n)).unwrap();
            strict.state = sim.state.clone();
            strict.params.fluid.pressure.stop_at_round_off = false;
            let (mut its, mut per) = (Vec::new(), Vec::new());
            for _ in 0..if n >= 128 { 3 } else { 7 } {
                let d = strict.step(dt).unwrap().clone();
                its.push(d.pressure.iterations as f64);
                per.push(strict.timers.get("pressure") * 1e3 / d.pressure.iterations.max(1) as f64);
            }
            let mpi = median(per);
            println!(
                "MGPCG to 1e-5 itself median {:>8.1} iterations, {mpi:.3} ms/iteration (ratio {:.2})",
                median(its),
                mpi / floor_ms
            );
        }
        println!("fluid bytes/cell           {:>9.1}", sim.fluid_bytes() as f64 / cells);
        // The original method at the same tolerance (1e-5 itself), from the same state (capped).
        let mut relax = Simulation::new(smoke_plume(n)).unwrap();
        relax.state = sim.state.clone();
        relax.params.fluid.pressure.solver = PressureSolver::Relaxation;
        relax.params.fluid.pressure.stop_at_round_off = false;
        relax.params.fluid.pressure.max_iterations = if n >= 128 { 100 } else { 500 };
        let t0 = std::time::Instant::now();
        let d = relax.step(dt).unwrap().clone();
        println!(
            "relaxation (SOR)    {:>6} iterations to {:.1e}{} ({:.0} ms)",
            d.pressure.iterations,
            d.pressure.residual,
            if d.pressure.converged {
                ""
            } else {
                " — hit the cap, not converged"
            },
            t0.elapsed().as_secs_f64() * 1e3
        );
        schemes(n, dt, false);
        advection_split(&sim.state.fluid.vel, &sim.geometry.masks.fixed, dt);
        periodic_box(n);
    }
}

/// The periodic box: the Arnold–Beltrami–Childress flow on `n³` cells at CFL 0.5, the default
/// (clamped cubic), trilinear and MacCormack advection one step each in turn: median full step
/// and advection stage (ms).
fn periodic_box(n: usize) {
    let variants = [
        ("semi_lagrangian_cubic", AdvectionScheme::SemiLagrangianCubic),
        ("semi_lagrangian", AdvectionScheme::SemiLagrangian),
        ("maccormack", AdvectionScheme::MacCormack),
    ];
    let dt = 0.5 * std::f32::consts::TAU / n as f32 / 3.0;
    let mut sims: Vec<Simulation> = variants
        .iter()
        .map(|&(_, a)| {
            let mut p = beltrami_flow(n);
            p.fluid.advection = a;
            let mut s = Simulation::new(p).unwrap();
            s.state.fluid.vel.fill_with(|c, x| beltrami_velocity(c, x, 0.0));
            for _ in 0..3 {
                s.step(dt).unwrap();
            }
            s
        })
        .collect();
    let rounds = if n >= 128 { 5 } else { 11 };
    let mut full = vec![Vec::new(); sims.len()];
    let mut adv = vec![Vec::new(); sims.len()];
    for _ in 0..rounds {
        for (i, sim) in sims.iter_mut().enumerate() {
            let t0 = std::time::Instant::now();
            sim.step(dt).unwrap();
            full[i].push(t0.elapsed().as_secs_f64() * 1e3);
            adv[i].push(sim.timers.get("advection") * 1e3);
        }
    }
    println!("periodic box (Beltrami) {n}³, dt = {dt:.4} s (alternating, {rounds} steps each):");
    for (i, (name, _)) in variants.iter().enumerate() {
        println!(
            "  {name:<24} full step {:>8.2} ms, advection {:>8.3} ms",
            median(full[i].clone()),
            median(adv[i].clone())
        );
    }
}

/// The parts of the semi-Lagrangian stage on one thread, each pass over every face of the three
/// components (the field advected by itself, as in the stage), median ns per face.
fn advection_split(vel: &MacVelocity, fixed: &[Vec<u8>; 3], dt: f32) {
    let d = vel.dims;
    let sv = VelocitySampler::new(vel, [false; 3]);
    let faces: usize = (0..3).map(|a| d.faces(a)).sum();
    let mut u1 = Vec::new();
    let mut out = vec![0.0f32; d.n.iter().max().unwrap() + 1];
    // `part`: 0 face-centre velocity, 1 + backtrace, 2 + trilinear, 3 + cubic, 4 eight-lane cubic.
    let mut pass = |part: usize| -> f64 {
        let mut acc = 0.0f32;
        let t0 = std::time::Instant::now();
        for a in 0..3 {
            let s = d.face_shape(a);
            for k in 0..s[2] {
                for j in 0..s[1] {
                    face_velocity_row(vel, a, j, k, [false; 3], &mut u1);
                    let base = d.face(a, 0, j, k);
                    let n8 = s[0] / 8 * 8;
                    let o = &mut out[..s[0]];
                    let first = if part == 4 {
                        let row = FaceRow {
                            axis: a,
                            j,
                            k,
                            u1: &u1,
                            qa: &vel.c[a][base..],
                            fixed: &fixed[a][base..],
                        };
                        sv.backtrace_row8(&sv, &row, dt, Interp::CatmullRom, &mut o[..n8]);
                        n8
                    } else {
                        0
                    };
                    for i in first..s[0] {
                        let x = d.face_pos(a, i, j, k);
                        o[i] = match part {
                            0 => u1[i][a],
                            1 => backtrace_from(&sv, x, u1[i], dt)[a],
                            2 => sv.component(a, backtrace_from(&sv, x, u1[i], dt)),
                            _ => sample_cubic(&vel.c[a], &d, a, backtrace_from(&sv, x, u1[i], dt), [false; 3]),
                        };
                    }
                    acc += o.iter().sum::<f32>();
                }
            }
        }
        std::hint::black_box(acc);
        t0.elapsed().as_secs_f64() * 1e9 / faces as f64
    };
    let names = [
        "face-centre velocity",
        "+ RK2 backtrace",
        "+ trilinear sample",
        "+ clamped cubic sample",
        "cubic, eight lanes",
    ];
    let mut t = vec![Vec::new(); names.len()];
    for _ in 0..5 {
        for (p, v) in t.iter_mut().enumerate() {
            v.push(pass(p));
        }
    }
    println!("default advection split, one thread, ns per face (cumulative):");
    for (name, v) in names.iter().zip(t) {
        println!("  {name:<24} {:>7.1}", median(v));
    }
}

/// Every advection scheme on the plume (`semi_lagrangian_only`: the semi-Lagrangian family), one
/// step of each in turn so that machine noise hits all alike: median full step and advection
/// stage (ms).
fn schemes(n: usize, dt: f32, semi_lagrangian_only: bool) {
    let variants: [(&str, AdvectionScheme, ViscousTimeScheme); 7] = [
        (
            "semi_lagrangian",
            AdvectionScheme::SemiLagrangian,
            ViscousTimeScheme::CrankNicolson,
        ),
        (
            "semi_lagrangian_cubic",
            AdvectionScheme::SemiLagrangianCubic,
            ViscousTimeScheme::CrankNicolson,
        ),
        (
            "maccormack",
            AdvectionScheme::MacCormack,
            ViscousTimeScheme::CrankNicolson,
        ),
        ("bfecc", AdvectionScheme::Bfecc, ViscousTimeScheme::CrankNicolson),
        (
            "conservative",
            AdvectionScheme::Conservative,
            ViscousTimeScheme::CrankNicolson,
        ),
        (
            "foster_metaxas",
            AdvectionScheme::FosterMetaxas,
            ViscousTimeScheme::CrankNicolson,
        ),
        (
            "cubic + backward Euler",
            AdvectionScheme::SemiLagrangianCubic,
            ViscousTimeScheme::BackwardEuler,
        ),
    ];
    let skipped = |a: AdvectionScheme| {
        semi_lagrangian_only && matches!(a, AdvectionScheme::Conservative | AdvectionScheme::FosterMetaxas)
    };
    // A scheme that refuses the plume's time step (Foster–Metaxas past its CFL limit) is dropped.
    let mut sims: Vec<Option<Simulation>> = variants
        .iter()
        .map(|&(_, a, v)| {
            if skipped(a) {
                return None;
            }
            let mut p = smoke_plume(n);
            p.fluid.advection = a;
            p.fluid.viscous_time = v;
            let mut s = Simulation::new(p).unwrap();
            (0..5).try_for_each(|_| s.step(dt).map(|_| ())).ok().map(|()| s)
        })
        .collect();
    let rounds = if n >= 128 { 5 } else { 15 };
    let mut full = vec![Vec::new(); sims.len()];
    let mut adv = vec![Vec::new(); sims.len()];
    for _ in 0..rounds {
        for (i, s) in sims.iter_mut().enumerate() {
            let Some(sim) = s else { continue };
            let t0 = std::time::Instant::now();
            if sim.step(dt).is_err() {
                *s = None;
                continue;
            }
            let s = sim;
            full[i].push(t0.elapsed().as_secs_f64() * 1e3);
            adv[i].push(s.timers.get("advection") * 1e3);
        }
    }
    println!("schemes at {n}³ (alternating, {rounds} steps each):");
    let plain = median(adv[0].clone());
    for (i, (name, ..)) in variants.iter().enumerate() {
        if sims[i].is_none() {
            if !skipped(variants[i].1) {
                println!("  {name:<24} refused the plume's time step");
            }
            continue;
        }
        let a = median(adv[i].clone());
        println!(
            "  {name:<24} full step {:>8.2} ms, advection {a:>8.3} ms ({:.2}× semi_lagrangian)",
            median(full[i].clone()),
            a / plain
        );
    }
}
