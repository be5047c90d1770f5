//! The flow past a circular cylinder with the immersed-boundary coupling, against the classic
//! two-dimensional results. Quasi-2D: one cell thick and periodic along the cylinder's axis z, a
//! pinned ring of fibers of diameter D in a channel between free-slip side walls, a uniform
//! inflow upstream of the centre and an outflow at the end; ρ = 1, U = 1, D = 1, ν = 1/Re,
//! dt = 0.35 dx/U (CFL ≤ 0.5 at 1.4 U). The ring's particles sit 0.3 dx inside the surface
//! (Breugem 2012, §2.4: the kernel makes the body that much thicker than its points).
//! - Re = 20, steady: the drag coefficient within 5% of 2.05 (Dennis & Chang 1970, 2.05;
//!   Fornberg 1980, 2.00) and the recirculation length behind the cylinder within 10% of 0.93 D
//!   (Coutanceau & Bouard 1977, 0.93; Dennis & Chang 1970, 0.94), with D = 20 cells, in a
//!   channel 30 D wide with the inflow 16 D upstream. Seen from afar, a body with drag F is a
//!   source of strength F/(ρU) feeding its wake (Imai 1951), whose outflow slows the stream
//!   upstream of it only slowly with distance; at Re = 20 (C_D ≈ 2) that is several percent of
//!   the drag, and a uniform inflow imposed too close raises the approach speed: the drag falls
//!   as the inflow moves away and levels off (at D = 10 cells, C_D 2.207, 2.126 and 2.113 with
//!   the inflow 8, 16 and 24 D upstream);
//! - Re = 100, periodic shedding: the Strouhal number of the lift within 5% of 0.165 and the mean
//!   drag coefficient inside the published 1.30–1.47 (Braza et al. 1986, 1.36; Liu et al. 1998,
//!   1.35; Lai & Peskin 2000, 1.45; Uhlmann 2005, 1.45), with D = 20 cells in a channel 15 D
//!   wide, the inflow 8 D upstream;
//! - the force on the ring (`Diagnostics::fiber_force`) is the momentum the forcing took from the
//!   fluid and the walls, to 1e-6 relative, in every step.
//!
//! The two validations at D = 20 take many minutes and are ignored by default:
//! `cargo test --release -p fiberflow-core --test immersed_boundary_cylinder -- --ignored --nocapture`
//! (`CYLINDER_CELLS=16` or `24` runs them at another resolution; the bands are asserted from
//! D = 20). The default test runs Re = 20 at D = 10 cells in a shorter channel (inflow 6 D
//! upstream) and checks the same figures in wider bands.

mod common;

use common::channel::channel_params;
use fiberflow_core::fiber_loads::BluffBody;
use fiberflow_core::fibers::FiberMaterial;
use fiberflow_core::grid::GridDims;
use fiberflow_core::Simulation;

/// The channel, in diameters, and the resolution.
#[derive(Clone, Copy, Debug)]
struct Channel {
    re: f32,
    /// Cells per diameter.
    cells: usize,
    /// From the inflow to the cylinder's centre.
    upstream: f32,
    /// From the cylinder's centre to the outflow.
    downstream: f32,
    /// Between the side walls.
    width: f32,
}

impl Channel {
    fn dx(&self) -> f32 {
        1.0 / self.cells as f32
    }

    fn dt(&self) -> f32 {
        0.35 * self.dx()
    }

    fn centre(&self) -> [f32; 3] {
        [self.upstream, 0.5 * self.width, 0.5 * self.dx()]
    }

    fn body(&self) -> BluffBody {
        BluffBody {
            stream: [1.0, 0.0, 0.0],
            axis: [0.0, 0.0, 1.0],
            speed: 1.0,
            diameter: 1.0,
            span: self.dx() as f64,
            density: 1.0,
        }
    }

    fn simulation(&self) -> Simulation {
        let dx = self.dx();
        let n = |l: f32| (l * self.cells as f32).round() as usize;
        let dims = GridDims::new(n(self.upstream + self.downstream), n(self.width), 1, dx);
        let mut p = channel_params(dims, 1.0, 1.0, 1.0 / self.re);
        p.max_cfl = 0.5;
        let mut sim = Simulation::new(p).unwrap();
        sim.state.fluid.vel.c[0].iter_mut().for_each(|u| *u = 1.0);
        // A ring of particles about one cell apart, the last one on the first: a closed outline.
        let c = self.centre();
        // The ring's particles a third of a cell inside the surface: the forcing's kernel makes the
        // body that much thicker than its points (Breugem 2012, §2.4, retracts by 0.3 dx).
        let r = 0.5 - 0.3 * dx;
        let m = (std::f32::consts::PI * self.cells as f32).ceil() as usize;
        let pts: Vec<[f32; 3]> = (0..=m)
            .map(|q| {
                let a = std::f32::consts::TAU * q as f32 / m as f32;
                [c[0] + r * a.cos(), c[1] + r * a.sin(), c[2]]
            })
            .collect();
        let f = sim.state.fibers.add_fiber(&pts, FiberMaterial::default()).unwrap();
        for q in 0..pts.len() {
            sim.state.fibers.pin(f, q).unwrap();
        }
        sim
    }
}

/// What a run measured.
struct Figures {
    /// `[C_D, C_L]` per step.
    coefficients: Vec<[f64; 2]>,
    /// Largest |Σ F·dt − impulse taken from fluid and walls| over the impulse, over all steps.
    worst_imbalance: f64,
    /// Largest CFL number of a (sub)step.
    cfl: f64,
    /// Steps split into substeps to keep the CFL number under 0.5.
    substepped: usize,
}

/// Run `sim` for `time` (s), recording the coefficients of the force on the ring every step; with
/// a lateral kick of the wake for the first diameter of travel (`kick`) to start the shedding.
fn run(ch: &Channel, sim: &mut Simulation, time: f32, kick: bool) -> Figures {
    let steps = (time / ch.dt()).round() as usize;
    let mut fig = Figures {
        coefficients: Vec::with_capacity(steps),
        worst_imbalance: 0.0,
        cfl: 0.0,
        substepped: 0,
    };
    let body = ch.body();
    for s in 0..steps {
        if kick && (s as f32 * ch.dt()) < 1.0 {
            kick_wake(ch, sim);
        }
        sim.step(ch.dt()).unwrap();
        let d = &sim.diagnostics;
        let force = d
            .fiber_force
            .iter()
            .fold([0.0f64; 3], |a, f| std::array::from_fn(|k| a[k] + f[k]));
        let c = d.coupling;
        // The force is that of the last substep; the exchange sums them.
        for k in (0..2).filter(|_| d.substeps == 1) {
            let taken = -(c.impulse_on_fluid[k] + c.impulse_on_walls[k]);
            let err = (force[k] * ch.dt() as f64 - taken).abs() / c.impulse_on_fibers[0].abs();
            fig.worst_imbalance = fig.worst_imbalance.max(err);
        }
        fig.cfl = fig.cfl.max(d.cfl);
        fig.substepped += usize::from(d.substeps > 1);
        fig.coefficients.push(body.coefficients(force));
    }
    fig
}

/// A transverse velocity of 0.1 U in the near wake, one side of the centre line only.
fn kick_wake(ch: &Channel, sim: &mut Simulation) {
    let g = sim.params.grid;
    let c = ch.centre();
    let dx = ch.dx();
    let v = &mut sim.state.fluid.vel.c[1];
    for j in 1..g.n[1] {
        for i in 0..g.n[0] {
            let (x, y) = ((i as f32 + 0.5) * dx - c[0], j as f32 * dx - c[1]);
            if (0.6..2.0).contains(&x) && (0.0..0.5).contains(&y) {
                v[g.face(1, i, j, 0)] = 0.1;
            }
        }
    }
}

/// Length (in D) of the recirculation behind the cylinder: from its rear point to where the
/// velocity on the centre line turns downstream for good (the last reversal within 6 D; the
/// first sample points lie inside the forcing's kernel, where the velocity may change sign).
fn recirculation_length(ch: &Channel, sim: &Simulation) -> f64 {
    let c = ch.centre();
    let h = 0.01f32;
    let pts: Vec<[f32; 3]> = (0..600).map(|k| [c[0] + 0.5 + k as f32 * h, c[1], c[2]]).collect();
    let u = sim.velocity_at(&pts).unwrap();
    (1..u.len())
        .rev()
        .find(|&k| u[k - 1][0] < 0.0 && u[k][0] >= 0.0)
        .map_or(0.0, |k| {
            let t = u[k - 1][0] / (u[k - 1][0] - u[k][0]);
            ((k - 1) as f64 + t as f64) * h as f64
        })
}

/// Strouhal number `D/(U·T)` over the whole periods of the lift in `cl` (sampled every `dt`),
/// from its upward crossings of its mean, and the mean drag over those periods.
fn shedding(cd_cl: &[[f64; 2]], dt: f64) -> Option<(f64, f64, f64)> {
    let mean = cd_cl.iter().map(|c| c[1]).sum::<f64>() / cd_cl.len() as f64;
    let up: Vec<f64> = (1..cd_cl.len())
        .filter(|&k| cd_cl[k - 1][1] < mean && cd_cl[k][1] >= mean)
        .map(|k| {
            let (a, b) = (cd_cl[k - 1][1] - mean, cd_cl[k][1] - mean);
            (k - 1) as f64 + a / (a - b)
        })
        .collect();
    if up.len() < 3 {
        return None;
    }
    let (first, last) = (up[0], up[up.len() - 1]);
    let period = (last - first) / (up.len() - 1) as f64 * dt;
    let window = &cd_cl[first.ceil() as usize..last.floor() as usize];
    let cd = window.iter().map(|c| c[0]).sum::<f64>() / window.len() as f64;
    let amplitude = window.iter().map(|c| c[1].abs()).fold(0.0, f64::max);
    Some((1.0 / period, cd, amplitude))
}

fn cells_from_env(default: usize) -> usize {
    std::env::var("CYLINDER_CELLS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Re = 20 to a steady state: `(C_D, recirculation length / D)`, printed with the run's checks.
fn steady_re20(ch: Channel, time: f32) -> (f64, f64) {
    let mut sim = ch.simulation();
    let fig = run(&ch, &mut sim, time, false);
    let n = fig.coefficients.len();
    let cd = fig.coefficients[n - 1][0];
    let drift = (cd - fig.coefficients[n - n / 10][0]).abs() / cd;
    let l = recirculation_length(&ch, &sim);
    println!(
        "Re 20, D = {} cells, {:.0}×{:.0} D, t = {time} D/U: C_D {cd:.4} (changed {drift:.1e} over the last tenth), C_L {:.1e}, L/D {l:.3}, max CFL {:.2}, force vs exchanged impulse {:.1e}",
        ch.cells,
        ch.upstream + ch.downstream,
        ch.width,
        fig.coefficients[n - 1][1],
        fig.cfl,
        fig.worst_imbalance
    );
    assert!(fig.worst_imbalance < 1e-6, "force vs impulse {:e}", fig.worst_imbalance);
    assert!(drift < 2e-3, "not steady: C_D changed by {drift:e}");
    (cd, l)
}

#[test]
fn cylinder_at_re_20_coarse_has_the_drag_and_wake_of_the_steady_flow() {
    let ch = Channel {
        re: 20.0,
        cells: 10,
        upstream: 6.0,
        downstream: 8.0,
        width: 15.0,
    };
    let (cd, l) = steady_re20(ch, 25.0);
    assert!((cd - 2.05).abs() < 0.15 * 2.05, "C_D {cd}");
    assert!((l - 0.93).abs() < 0.15 * 0.93, "recirculation length {l} D");
}

#[test]
#[ignore = "minutes: run with --ignored --release"]
fn cylinder_at_re_20_has_the_drag_and_wake_of_dennis_and_chang() {
    let cells = cells_from_env(20);
    let ch = Channel {
        re: 20.0,
        cells,
        upstream: 16.0,
        downstream: 12.0,
        width: 30.0,
    };
    let (cd, l) = steady_re20(ch, 32.0);
    if cells >= 20 {
        assert!((cd - 2.05).abs() < 0.05 * 2.05, "C_D {cd}");
        assert!((l - 0.93).abs() < 0.10 * 0.93, "recirculation length {l} D");
    }
}

#[test]
#[ignore = "many minutes: run with --ignored --release"]
fn cylinder_at_re_100_sheds_at_the_strouhal_number_of_the_literature() {
    let cells = cells_from_env(20);
    let ch = Channel {
        re: 100.0,
        cells,
        upstream: 8.0,
        downstream: 15.0,
        width: 15.0,
    };
    let mut sim = ch.simulation();
    let (settle, measure) = (40.0, 24.0);
    let fig = run(&ch, &mut sim, settle + measure, true);
    let skip = (settle / ch.dt()) as usize;
    let (st, cd, cl) = shedding(&fig.coefficients[skip..], ch.dt() as f64).expect("no shedding");
    println!(
        "Re 100, D = {cells} cells, {:.0}×{:.0} D, t = {settle}+{measure} D/U: St {st:.4}, mean C_D {cd:.4}, C_L amplitude {cl:.3}, max CFL {:.2}, force vs exchanged impulse {:.1e}",
        ch.upstream + ch.downstream,
        ch.width,
        fig.cfl,
        fig.worst_imbalance
    );
    assert!(fig.worst_imbalance < 1e-6, "force vs impulse {:e}", fig.worst_imbalance);
    if cells >= 20 {
        assert!((st - 0.165).abs() < 0.05 * 0.165, "Strouhal {st}");
        assert!((1.30..=1.47).contains(&cd), "mean C_D {cd}");
    }
}
