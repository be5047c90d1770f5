//! Pressure-projection kernel benchmark (prints figures; not a pass/fail test).
//!
//! A smoke-plume-like domain — closed box, outflow top, a disk inflow at the bottom, a sphere
//! obstacle — at 32³, 64³, 128³, with a divergent field (a buoyant column plus noise). For each size:
//! MGPCG iterations to 1e-5 from a cold start, median ms per solve and per iteration, the ratio of
//! that to the memory-bandwidth floor (≈120 bytes per cell per iteration at ≈11 GB/s), a warm-started
//! solve of a slightly changed field (what a time step sees), the workspace bytes per cell, and the
//! Jacobi-PCG and red–black SOR iteration counts at the same tolerance (SOR capped in time).
//!
//! Run: `cargo bench -p fiberflow-core --bench pressure` (add `-- 32 64` to pick sizes).

use fiberflow_core::fluid::boundary;
use fiberflow_core::fluid::project::{project, PressureWorkspace};
use fiberflow_core::fluid::{PressureParams, PressureSolver, SolveStats};
use fiberflow_core::grid::{
    Boundary, CellFlags, DomainBoundaries, Face, FaceMasks, GridDims, InflowProfile, MacVelocity, Obstacle,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

const RHO: f32 = 1.0;
const TOL: f64 = 1e-5;
/// Bytes moved per cell per MGPCG iteration at the floor, and the machine's sustained bandwidth.
const FLOOR_BYTES_PER_CELL: f64 = 120.0;
const BANDWIDTH: f64 = 11e9;
/// Wall-clock budget for the SOR run at one size (s).
const SOR_BUDGET_S: f64 = 4.0;

struct Setup {
    flags: CellFlags,
    masks: FaceMasks,
    bc: DomainBoundaries,
    dt: f32,
}

fn setup(n: usize) -> Setup {
    let dims = GridDims::new(n, n, n, 1.0 / n as f32);
    let mut bc = DomainBoundaries::closed();
    bc.set(Face::ZMax, Boundary::Outflow);
    bc.set(
        Face::ZMin,
        Boundary::Inflow {
            speed: 1.0,
            profile: InflowProfile::Disk {
                center: [0.5, 0.5, 0.0],
                radius: 0.12,
            },
        },
    );
    let obstacles = [Obstacle::Sphere {
        center: [0.5, 0.5, 0.55],
        radius: 0.15,
    }];
    let flags = CellFlags::from_obstacles(dims, &obstacles);
    let masks = FaceMasks::build(&flags, &bc);
    // CFL ≈ 1 at 1 m/s.
    Setup {
        flags,
        masks,
        bc,
        dt: dims.dx,
    }
}

/// A buoyant column (w up to 2 m/s around the axis) plus uniform noise of amplitude `noise`, plus
/// (for `change > 0`) a second, fresh noise of amplitude `change`: the next step's field.
fn field(s: &Setup, seed: u64, noise: f32, change: f32) -> MacVelocity {
    let dims = s.flags.dims;
    let mut vel = MacVelocity::zeros(dims);
    vel.fill_with(|axis, p| {
        if axis != 2 {
            return 0.0;
        }
        let r2 = (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2);
        2.0 * (-r2 / 0.02).exp() * (1.0 - p[2])
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rng2 = ChaCha8Rng::seed_from_u64(seed + 1000);
    for c in vel.c.iter_mut() {
        for x in c.iter_mut() {
            *x += noise * rng.gen_range(-1.0f32..1.0) + change * rng2.gen_range(-1.0f32..1.0);
        }
    }
    boundary::enforce(&mut vel, &s.masks, &s.bc);
    vel
}

fn solve(
    s: &Setup,
    ws: &mut PressureWorkspace,
    vel: &MacVelocity,
    p: &mut [f32],
    solver: PressureSolver,
    max_iterations: usize,
) -> (SolveStats, f64) {
    let mut v = vel.clone();
    let params = PressureParams {
        solver,
        tolerance: TOL,
        max_iterations,
        ..Default::default()
    };
    let t = Instant::now();
    let stats = project(&mut v, p, &s.flags, &s.masks, &s.bc, RHO, s.dt, &params, ws).unwrap();
    (stats, t.elapsed().as_secs_f64() * 1e3)
}

/// CPU time (ms) of all threads of this process so far (Linux; 0 elsewhere).
fn cpu_ms() -> f64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    dir.filter_map(|e| std::fs::read_to_string(e.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        / 1e6
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect::<Vec<_>>();
    let sizes = if sizes.is_empty() { vec![32, 64, 128] } else { sizes };
    println!(
        "pressure projection bench: plume box (outflow top, disk inflow, sphere), tol {TOL:e}, {} threads",
        rayon::current_num_threads()
    );
    for n in sizes {
        let s = setup(n);
        let cells = s.flags.dims.cells() as f64;
        let mut ws = PressureWorkspace::new(&s.flags, &s.masks, &s.bc);
        let bytes_per_cell = ws.bytes() as f64 / cells;
        let vel = field(&s, 1, 0.5, 0.0);
        let reps = if n >= 128 { 5 } else { 11 };

        // Cold MGPCG solves.
        let mut times = Vec::new();
        let cpu0 = cpu_ms();
        let mut cold = SolveStats::default();
        let mut p_cold = vec![0.0f32; s.flags.dims.cells()];
        for _ in 0..reps {
            let mut p = vec![0.0f32; s.flags.dims.cells()];
            let (st, ms) = solve(&s, &mut ws, &vel, &mut p, PressureSolver::Mgpcg, 500);
            times.push(ms);
            cold = st;
            p_cold = p;
        }
        let cpu_iter_ms = (cpu_ms() - cpu0) / (reps * cold.iterations.max(1)) as f64;
        let solve_ms = median(times);
        let iter_ms = solve_ms / cold.iterations.max(1) as f64;
        let floor_ms = FLOOR_BYTES_PER_CELL * cells / BANDWIDTH * 1e3;

        // Warm start: the same field plus a fresh 2 % change (a step's worth), from the last pressure.
        let next = field(&s, 1, 0.5, 0.01);
        let mut warm_times = Vec::new();
        let mut warm = SolveStats::default();
        for _ in 0..reps {
            let mut p = p_cold.clone();
            let (st, ms) = solve(&s, &mut ws, &next, &mut p, PressureSolver::Mgpcg, 500);
            warm_times.push(ms);
            warm = st;
        }
        let warm_ms = median(warm_times);

        // Jacobi-PCG.
        let mut p = vec![0.0f32; s.flags.dims.cells()];
        let (pcg, pcg_ms) = solve(&s, &mut ws, &vel, &mut p, PressureSolver::Pcg, 5000);

        // Red–black SOR, capped so that it stays within the time budget.
        let mut p = vec![0.0f32; s.flags.dims.cells()];
        let (probe, probe_ms) = solve(&s, &mut ws, &vel, &mut p, PressureSolver::Relaxation, 1);
        let per_sweep_ms = probe_ms / probe.iterations.max(1) as f64;
        let sor_cap = ((SOR_BUDGET_S * 1e3 / per_sweep_ms) as usize).clamp(20, 100_000);
        let mut p = vec![0.0f32; s.flags.dims.cells()];
        let (sor, sor_ms) = solve(
            &s,
            &mut ws,
            &vel,
            &mut p,
            PressureSolver::Relaxation,
            sor_cap.div_ceil(20),
        );

        println!(
            "\n{n}^3 ({} fluid cells), workspace {bytes_per_cell:.1} bytes/cell",
            s.flags.fluid_cells()
        );
        println!(
            "  MGPCG cold: {} iterations to {:.1e}, median {solve_ms:.2} ms/solve, {iter_ms:.2} ms/iteration; \
             floor {floor_ms:.2} ms/iteration (120 B/cell at 11 GB/s), ratio {:.2}; \
             CPU time {cpu_iter_ms:.2} ms/iteration summed over threads",
            cold.iterations,
            cold.residual,
            iter_ms / floor_ms
        );
        println!(
            "  MGPCG warm (changed field): {} iterations to {:.1e}, median {warm_ms:.2} ms/solve",
            warm.iterations, warm.residual
        );
        println!(
            "  PCG (Jacobi): {} iterations to {:.1e}, {pcg_ms:.0} ms{}",
            pcg.iterations,
            pcg.residual,
            if pcg.converged { "" } else { " (hit the cap)" }
        );
        println!(
            "  Relaxation (RB-SOR, omega 1.7): {} iterations to {:.1e}, {sor_ms:.0} ms{}",
            sor.iterations,
            sor.residual,
            if sor.converged {
                String::new()
            } else {
                format!(" (hit the cap of {} sweeps ≈ {SOR_BUDGET_S} s)", sor.iterations)
            }
        );
    }
}
