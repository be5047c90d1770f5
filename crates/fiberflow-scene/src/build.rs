//! From a parsed [`Scene`] to the core's [`SimParams`] and the initial fibers and tracers, with
//! every range and consistency check done here, each failure naming its key path.
//!
//! Fiber generators are expanded into plain particle lists ([`FiberInit`]) whatever the fiber model;
//! the Python bindings hand them to the core.

use crate::format::*;
use crate::{Invalid, Seg};
use fiberflow_core::coupling::{CouplingMode, CouplingParams, DragIntegration, DragLaw as CoreDragLaw, Kernel};
use fiberflow_core::fibers::{Drive, FiberIntegrator, FiberMaterial, FiberParams, FiberSet, StretchStiffness};
use fiberflow_core::fluid::{AdvectionScheme, PressureSolver};
use fiberflow_core::grid::{Boundary, CellFlags, DomainBoundaries, GridDims, InflowProfile, Obstacle};
use fiberflow_core::tracers::{TracerIntegrator as CoreTracerIntegrator, TracerParams, TracerSource};
use fiberflow_core::SimParams;

/// Bytes per grid cell assumed by the memory estimate: the fluid state and all solver workspace
/// (the core's budget is at most 120 bytes per cell).
pub const BYTES_PER_CELL: usize = 120;
/// Bytes per fiber particle and per tracer assumed by the memory estimate.
pub const BYTES_PER_PARTICLE: usize = 256;
pub const BYTES_PER_TRACER: usize = 64;
/// Largest tracer count accepted.
pub const MAX_TRACERS: i64 = 10_000_000;

/// One fiber's initial particles and settings, in SI units, indices resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct FiberInit {
    pub positions: Vec<[f64; 3]>,
    /// Pinned particle indices (sorted, unique).
    pub pinned: Vec<usize>,
    /// Driven particles: index and motion.
    pub drives: Vec<(usize, DriveSpec)>,
    pub material: Material,
    /// Mass per unit length (kg/m), resolved from `linear_density` or `density`.
    pub linear_density: f64,
}

/// Everything a simulation needs from a scene.
#[derive(Clone, Debug)]
pub struct Built {
    pub name: String,
    pub description: String,
    pub params: SimParams,
    /// Time step (s).
    pub dt: f64,
    /// End time (s).
    pub end: f64,
    /// Output frames per simulated second.
    pub fps: f64,
    /// Steps between frames, ≥ 1.
    pub steps_per_frame: u64,
    /// Frames of a full run, the initial state included.
    pub frames: u64,
    /// Constant part of the body acceleration (m/s²) and the oscillation (amplitude, period).
    pub base_acceleration: [f64; 3],
    pub oscillation: Option<([f64; 3], f64)>,
    pub fibers: Vec<FiberInit>,
    /// The fibers as the core holds them (pins and drives set).
    pub fiber_set: FiberSet,
    pub tracers: Option<Tracers>,
    pub output: Output,
    /// Estimated memory (bytes) of the whole simulation.
    pub memory_bytes: usize,
}

impl Built {
    /// The fluid body acceleration (m/s²) at time `t` (s).
    pub fn body_acceleration_at(&self, t: f64) -> [f32; 3] {
        let mut g = self.base_acceleration;
        if let Some((amp, period)) = self.oscillation {
            let s = (2.0 * std::f64::consts::PI * t / period).sin();
            for a in 0..3 {
                g[a] += amp[a] * s;
            }
        }
        [g[0] as f32, g[1] as f32, g[2] as f32]
    }
}

fn p(keys: &[&str]) -> Vec<Seg> {
    keys.iter().map(|k| Seg::Key(k.to_string())).collect()
}

fn pi(prefix: &[Seg], rest: &[&str]) -> Vec<Seg> {
    let mut v = prefix.to_vec();
    v.extend(rest.iter().map(|k| Seg::Key(k.to_string())));
    v
}

fn err<T>(path: Vec<Seg>, msg: impl Into<String>) -> Result<T, Invalid> {
    Err(Invalid::new(path, msg))
}

fn positive(x: f64, path: Vec<Seg>) -> Result<(), Invalid> {
    if x > 0.0 && x.is_finite() {
        Ok(())
    } else {
        err(path, format!("must be > 0 (got {x})"))
    }
}

fn non_negative(x: f64, path: Vec<Seg>) -> Result<(), Invalid> {
    if x >= 0.0 && x.is_finite() {
        Ok(())
    } else {
        err(path, format!("must be ≥ 0 (got {x})"))
    }
}

fn finite3(v: [f64; 3], path: Vec<Seg>) -> Result<(), Invalid> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        err(path, format!("must be finite (got {v:?})"))
    }
}

fn f32x3(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

/// Memory the machine has available (bytes), from /proc/meminfo; 8 GiB where unknown.
pub fn available_memory() -> usize {
    let fallback = 8usize << 30;
    let Ok(s) = std::fs::read_to_string("/proc/meminfo") else {
        return fallback;
    };
    for line in s.lines() {
        if let Some(rest) = line.strip_prefix("MemAvailable:") {
            let kb: usize = rest.trim().trim_end_matches("kB").trim().parse().unwrap_or(0);
            if kb > 0 {
                return kb * 1024;
            }
        }
    }
    fallback
}

fn human_bytes(b: usize) -> String {
    let b = b as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    }
}

/// Resolve the grid from two or three of size, resolution, dx.
fn grid(d: &Domain) -> Result<GridDims, Invalid> {
    if let Some(dx) = d.dx {
        positive(dx, p(&["domain", "dx"]))?;
    }
    if let Some(size) = d.size {
        for (a, &s) in size.iter().enumerate() {
            if !(s > 0.0 && s.is_finite()) {
                return err(
                    vec![Seg::Key("domain".into()), Seg::Key("size".into()), Seg::Index(a)],
                    format!("must be > 0 (got {s})"),
                );
            }
        }
    }
    if let Some(res) = d.resolution {
        for (a, &n) in res.iter().enumerate() {
            if n < 2 {
                return err(
                    p(&["domain", "resolution"]),
                    format!(
                        "grid too small: at least 2 cells per axis (got {n} along {})",
                        ["x", "y", "z"][a]
                    ),
                );
            }
        }
    }
    let (n, dx) = match (d.size, d.resolution, d.dx) {
        (Some(size), Some(res), dx) => {
            let dxs: Vec<f64> = (0..3).map(|a| size[a] / res[a] as f64).collect();
            let dx0 = dxs[0];
            if dxs.iter().any(|&x| ((x - dx0) / dx0).abs() > 1e-6) {
                return err(
                    p(&["domain", "resolution"]),
                    format!("cells must be cubic: size/resolution differ per axis ({dxs:?} m)"),
                );
            }
            if let Some(dx) = dx {
                if ((dx - dx0) / dx0).abs() > 1e-6 {
                    return err(
                        p(&["domain", "dx"]),
                        format!("= {dx} disagrees with size/resolution = {dx0}"),
                    );
                }
            }
            ([res[0] as usize, res[1] as usize, res[2] as usize], dx0)
        }
        (Some(size), None, Some(dx)) => {
            let mut n = [0usize; 3];
            for a in 0..3 {
                let cells = size[a] / dx;
                let r = cells.round();
                if (cells - r).abs() > 1e-6 * cells.max(1.0) {
                    return err(
                        vec![Seg::Key("domain".into()), Seg::Key("size".into()), Seg::Index(a)],
                        format!("{} m is not a whole number of cells of dx = {dx} m", size[a]),
                    );
                }
                if r < 2.0 {
                    return err(
                        p(&["domain", "dx"]),
                        format!(
                            "grid too small: at least 2 cells per axis (got {r} along {})",
                            ["x", "y", "z"][a]
                        ),
                    );
                }
                if r > 1e6 {
                    return err(
                        p(&["domain", "dx"]),
                        format!("grid too large: {r} cells along one axis"),
                    );
                }
                n[a] = r as usize;
            }
            (n, dx)
        }
        (None, Some(res), Some(dx)) => ([res[0] as usize, res[1] as usize, res[2] as usize], dx),
        _ => return err(p(&["domain"]), "give two of `size`, `resolution` and `dx`"),
    };
    Ok(GridDims::new(n[0], n[1], n[2], dx as f32))
}

fn boundary(spec: &BoundarySpec, path: &[Seg]) -> Result<Boundary, Invalid> {
    Ok(match spec {
        BoundarySpec::NoSlip => Boundary::NoSlip,
        BoundarySpec::FreeSlip => Boundary::FreeSlip,
        BoundarySpec::MovingWall { velocity } => {
            finite3(*velocity, pi(path, &["velocity"]))?;
            Boundary::MovingWall {
                velocity: f32x3(*velocity),
            }
        }
        BoundarySpec::Inflow {
            speed,
            profile,
            center,
            radius,
        } => {
            if !speed.is_finite() {
                return err(pi(path, &["speed"]), format!("must be finite (got {speed})"));
            }
            let profile = match profile {
                ProfileKind::Disk => {
                    let Some(c) = center else {
                        return err(pi(path, &["profile"]), "profile \"disk\" needs `center`");
                    };
                    let Some(r) = radius else {
                        return err(pi(path, &["profile"]), "profile \"disk\" needs `radius`");
                    };
                    finite3(*c, pi(path, &["center"]))?;
                    positive(*r, pi(path, &["radius"]))?;
                    InflowProfile::Disk {
                        center: f32x3(*c),
                        radius: *r as f32,
                    }
                }
                other => {
                    if center.is_some() || radius.is_some() {
                        return err(pi(path, &["profile"]), "`center` and `radius` need profile = \"disk\"");
                    }
                    if *other == ProfileKind::Parabolic {
                        InflowProfile::Parabolic
                    } else {
                        InflowProfile::Uniform
                    }
                }
            };
            Boundary::Inflow {
                speed: *speed as f32,
                profile,
            }
        }
        BoundarySpec::Outflow => Boundary::Outflow,
        BoundarySpec::Periodic => Boundary::Periodic,
    })
}

fn boundaries(b: &Boundaries) -> Result<DomainBoundaries, Invalid> {
    let mut out = DomainBoundaries::closed();
    let faces = b.faces();
    for (f, (name, spec)) in faces.iter().enumerate() {
        if let Some(spec) = spec {
            out.faces[f] = boundary(spec, &p(&["boundaries", name]))?;
        }
    }
    for axis in 0..3 {
        let (la, a) = faces[2 * axis];
        let (lb, b) = faces[2 * axis + 1];
        let pa = matches!(a, Some(BoundarySpec::Periodic));
        let pb = matches!(b, Some(BoundarySpec::Periodic));
        if pa != pb {
            let (bad, good, other) = if pa { (lb, la, b) } else { (la, lb, a) };
            let kind = other.as_ref().map_or("no_slip", |s| s.type_name());
            let msg = if kind == "inflow" {
                format!("inflow on a periodic axis ({good} is periodic)")
            } else {
                format!("periodic must be set on both faces of an axis ({good} is periodic, {bad} is {kind})")
            };
            return err(p(&["boundaries", bad]), msg);
        }
    }
    Ok(out)
}

fn obstacle(o: &ObstacleSpec, path: &[Seg]) -> Result<Obstacle, Invalid> {
    Ok(match o {
        ObstacleSpec::Box { min, max } => {
            finite3(*min, pi(path, &["min"]))?;
            finite3(*max, pi(path, &["max"]))?;
            if (0..3).any(|a| max[a] <= min[a]) {
                return err(
                    pi(path, &["max"]),
                    format!("must exceed min on every axis ({min:?} → {max:?})"),
                );
            }
            Obstacle::Box {
                min: f32x3(*min),
                max: f32x3(*max),
            }
        }
        ObstacleSpec::Sphere { center, radius } => {
            finite3(*center, pi(path, &["center"]))?;
            positive(*radius, pi(path, &["radius"]))?;
            Obstacle::Sphere {
                center: f32x3(*center),
                radius: *radius as f32,
            }
        }
    })
}

fn resolve_index(i: i64, n: usize, path: Vec<Seg>) -> Result<usize, Invalid> {
    let r = if i < 0 { n as i64 + i } else { i };
    if r < 0 || r >= n as i64 {
        return err(
            path,
            format!("particle index {i} is out of range for a fiber of {n} particles"),
        );
    }
    Ok(r as usize)
}

fn material(m: &Material, path: &[Seg]) -> Result<f64, Invalid> {
    positive(m.radius, pi(path, &["radius"]))?;
    if let Some(d) = m.density {
        positive(d, pi(path, &["density"]))?;
    }
    if let Some(l) = m.linear_density {
        positive(l, pi(path, &["linear_density"]))?;
    }
    if m.axial_rigidity.is_some() && m.spring_constant.is_some() {
        return err(
            pi(path, &["spring_constant"]),
            "give either `axial_rigidity` or `spring_constant`, not both",
        );
    }
    if let Some(ea) = m.axial_rigidity {
        non_negative(ea, pi(path, &["axial_rigidity"]))?;
    }
    if let Some(k) = m.spring_constant {
        non_negative(k, pi(path, &["spring_constant"]))?;
    }
    non_negative(m.bending_stiffness, pi(path, &["bending_stiffness"]))?;
    non_negative(m.damping, pi(path, &["damping"]))?;
    non_negative(m.drag, pi(path, &["drag"]))?;
    let area = std::f64::consts::PI * m.radius * m.radius;
    Ok(m.linear_density
        .unwrap_or_else(|| m.density.unwrap_or(DEFAULT_FIBER_DENSITY) * area))
}

/// The core's material for a scene material of mass per length `lin` (kg/m).
pub fn core_material(m: &Material, lin: f64, kernel: KernelKind) -> FiberMaterial {
    FiberMaterial {
        linear_density: lin as f32,
        radius: m.radius as f32,
        stretch: match (m.spring_constant, m.axial_rigidity) {
            (Some(k), _) => StretchStiffness::SpringConstant(k as f32),
            (None, ea) => StretchStiffness::AxialRigidity(ea.unwrap_or(DEFAULT_AXIAL_RIGIDITY) as f32),
        },
        stretch_damping: m.damping as f32,
        bending_stiffness: m.bending_stiffness as f32,
        drag: match m.drag_law {
            DragLaw::SlenderBody => CoreDragLaw::SlenderBody,
            DragLaw::Constant => CoreDragLaw::Constant { c: m.drag as f32 },
        },
        kernel: match kernel {
            KernelKind::Trilinear => Kernel::Trilinear,
            KernelKind::Peskin4 => Kernel::Peskin4,
        },
    }
}

/// The core's drive for a scene drive of a particle starting at `x0`; `end` is the scene's end time.
fn core_drive(d: &DriveSpec, x0: [f64; 3], end: f64) -> Drive {
    match d {
        DriveSpec::Sinusoid {
            amplitude,
            frequency,
            phase,
            ..
        } => Drive::Sinusoid {
            amplitude: f32x3(*amplitude),
            frequency: *frequency as f32,
            phase: *phase as f32,
        },
        DriveSpec::Linear {
            velocity, start, stop, ..
        } => {
            let stop = stop.unwrap_or(end.max(*start));
            let t = stop - start;
            let x1 = [
                x0[0] + velocity[0] * t,
                x0[1] + velocity[1] * t,
                x0[2] + velocity[2] * t,
            ];
            Drive::Path {
                times: vec![*start as f32, stop as f32],
                points: vec![f32x3(x0), f32x3(x1)],
            }
        }
        DriveSpec::Path { times, points, .. } => Drive::Path {
            times: times.iter().map(|&t| t as f32).collect(),
            points: points.iter().map(|&p| f32x3(p)).collect(),
        },
    }
}

fn drive(d: &DriveSpec, n: usize, path: &[Seg]) -> Result<(usize, DriveSpec), Invalid> {
    let idx = match d {
        DriveSpec::Sinusoid {
            particle,
            amplitude,
            frequency,
            phase,
        } => {
            finite3(*amplitude, pi(path, &["amplitude"]))?;
            positive(*frequency, pi(path, &["frequency"]))?;
            if !phase.is_finite() {
                return err(pi(path, &["phase"]), "must be finite");
            }
            *particle
        }
        DriveSpec::Linear {
            particle,
            velocity,
            start,
            stop,
        } => {
            finite3(*velocity, pi(path, &["velocity"]))?;
            non_negative(*start, pi(path, &["start"]))?;
            if let Some(s) = stop {
                if s.is_nan() || *s < *start {
                    return err(pi(path, &["stop"]), format!("must be ≥ start = {start} (got {s})"));
                }
            }
            *particle
        }
        DriveSpec::Path {
            particle,
            times,
            points,
        } => {
            if times.is_empty() || times.len() != points.len() {
                return err(
                    pi(path, &["points"]),
                    format!(
                        "needs one point per time ({} times, {} points)",
                        times.len(),
                        points.len()
                    ),
                );
            }
            if times
                .windows(2)
                .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            {
                return err(pi(path, &["times"]), "must be strictly increasing");
            }
            *particle
        }
    };
    Ok((resolve_index(idx, n, pi(path, &["particle"]))?, d.clone()))
}

/// Expand one fiber spec into particle lists.
fn fibers_of(spec: &FiberSpec, path: &[Seg], extent: [f64; 3]) -> Result<Vec<FiberInit>, Invalid> {
    let count_ok = |n: i64, key: &str| -> Result<usize, Invalid> {
        if n < 2 {
            return err(
                pi(path, &[key]),
                format!("a fiber needs at least 2 particles (got {n})"),
            );
        }
        if n > 1_000_000 {
            return err(pi(path, &[key]), format!("too many particles per fiber ({n})"));
        }
        Ok(n as usize)
    };
    let unit = |d: [f64; 3], key: &str| -> Result<[f64; 3], Invalid> {
        finite3(d, pi(path, &[key]))?;
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if l.is_nan() || l <= 0.0 {
            return err(pi(path, &[key]), "must be a non-zero vector");
        }
        Ok([d[0] / l, d[1] / l, d[2] / l])
    };
    let line = |start: [f64; 3], dir: [f64; 3], length: f64, n: usize| -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let s = length * i as f64 / (n - 1) as f64;
                [start[0] + s * dir[0], start[1] + s * dir[1], start[2] + s * dir[2]]
            })
            .collect()
    };
    let mat_path = pi(path, &["material"]);
    let make = |positions: Vec<[f64; 3]>, pinned: &[i64], drives: &[DriveSpec], m: &Material| {
        let n = positions.len();
        let lin = material(m, &mat_path)?;
        let mut pins = Vec::new();
        for (q, &i) in pinned.iter().enumerate() {
            let mut pp = pi(path, &["pinned"]);
            pp.push(Seg::Index(q));
            pins.push(resolve_index(i, n, pp)?);
        }
        pins.sort_unstable();
        pins.dedup();
        let mut dr = Vec::new();
        for (q, d) in drives.iter().enumerate() {
            let mut dp = pi(path, &["drive"]);
            dp.push(Seg::Index(q));
            dr.push(drive(d, n, &dp)?);
        }
        Ok::<FiberInit, Invalid>(FiberInit {
            positions,
            pinned: pins,
            drives: dr,
            material: m.clone(),
            linear_density: lin,
        })
    };
    let root_pins = |k: i64, n: usize| -> Result<Vec<i64>, Invalid> {
        if k < 0 || k as usize > n {
            return err(
                pi(path, &["root_pins"]),
                format!("must be between 0 and the particle count {n} (got {k})"),
            );
        }
        Ok((0..k).collect())
    };
    let out = match spec {
        FiberSpec::Explicit {
            positions,
            pinned,
            drive,
            material,
        } => {
            if positions.len() < 2 {
                return err(
                    pi(path, &["positions"]),
                    format!("a fiber needs at least 2 particles (got {})", positions.len()),
                );
            }
            for (q, x) in positions.iter().enumerate() {
                let mut pp = pi(path, &["positions"]);
                pp.push(Seg::Index(q));
                finite3(*x, pp)?;
            }
            vec![make(positions.clone(), pinned, drive, material)?]
        }
        FiberSpec::Strand {
            start,
            direction,
            length,
            particles,
            pinned,
            drive,
            material,
        }
        | FiberSpec::Rope {
            start,
            direction,
            length,
            particles,
            pinned,
            drive,
            material,
        } => {
            let n = count_ok(*particles, "particles")?;
            finite3(*start, pi(path, &["start"]))?;
            let d = unit(*direction, "direction")?;
            positive(*length, pi(path, &["length"]))?;
            if matches!(spec, FiberSpec::Rope { .. }) && drive.is_empty() {
                return err(pi(path, &["drive"]), "a rope needs at least one drive");
            }
            vec![make(line(*start, d, *length, n), pinned, drive, material)?]
        }
        FiberSpec::Grid {
            root_min,
            root_max,
            count,
            direction,
            length,
            particles,
            root_pins: k,
            drive,
            material,
        } => {
            let n = count_ok(*particles, "particles")?;
            let d = unit(*direction, "direction")?;
            positive(*length, pi(path, &["length"]))?;
            finite3(*root_min, pi(path, &["root_min"]))?;
            finite3(*root_max, pi(path, &["root_max"]))?;
            if count[0] < 1 || count[1] < 1 || count[0] * count[1] > 1_000_000 {
                return err(
                    pi(path, &["count"]),
                    format!("needs 1 to 1e6 strands per axis product (got {count:?})"),
                );
            }
            // The two in-plane axes: the axes other than the direction's dominant one.
            let normal = (0..3)
                .max_by(|&a, &b| d[a].abs().partial_cmp(&d[b].abs()).unwrap())
                .unwrap_or(2);
            if (root_max[normal] - root_min[normal]).abs() > 1e-12 {
                return err(
                    pi(path, &["root_max"]),
                    format!(
                        "the root rectangle must be flat along the growth axis {}",
                        ["x", "y", "z"][normal]
                    ),
                );
            }
            let plane: Vec<usize> = (0..3).filter(|&a| a != normal).collect();
            let pins = root_pins(*k, n)?;
            let mut v = Vec::new();
            for b in 0..count[1] {
                for a in 0..count[0] {
                    let mut root = *root_min;
                    for (q, &ax) in plane.iter().enumerate() {
                        let c = count[q];
                        let idx = if q == 0 { a } else { b };
                        let s = if c == 1 { 0.5 } else { idx as f64 / (c - 1) as f64 };
                        root[ax] = root_min[ax] + s * (root_max[ax] - root_min[ax]);
                    }
                    v.push(make(line(root, d, *length, n), &pins, drive, material)?);
                }
            }
            v
        }
        FiberSpec::Bundle {
            root,
            radius,
            count,
            direction,
            length,
            particles,
            root_pins: k,
            seed,
            material,
        } => {
            let n = count_ok(*particles, "particles")?;
            let d = unit(*direction, "direction")?;
            positive(*length, pi(path, &["length"]))?;
            non_negative(*radius, pi(path, &["radius"]))?;
            finite3(*root, pi(path, &["root"]))?;
            if *count < 1 || *count > 1_000_000 {
                return err(pi(path, &["count"]), format!("must be 1 to 1e6 (got {count})"));
            }
            // Two unit vectors spanning the plane normal to d.
            let helper = if d[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let e1 = normalize(cross(d, helper));
            let e2 = cross(d, e1);
            let mut rng = SplitMix64(*seed);
            let pins = root_pins(*k, n)?;
            let mut v = Vec::new();
            for _ in 0..*count {
                let r = radius * rng.unit().sqrt();
                let th = 2.0 * std::f64::consts::PI * rng.unit();
                let (c, s) = (r * th.cos(), r * th.sin());
                let start = [
                    root[0] + c * e1[0] + s * e2[0],
                    root[1] + c * e1[1] + s * e2[1],
                    root[2] + c * e1[2] + s * e2[2],
                ];
                v.push(make(line(start, d, *length, n), &pins, &[], material)?);
            }
            v
        }
        FiberSpec::Random {
            count,
            length,
            particles,
            region_min,
            region_max,
            seed,
            material,
        } => {
            let n = count_ok(*particles, "particles")?;
            positive(*length, pi(path, &["length"]))?;
            if *count < 1 || *count > 1_000_000 {
                return err(pi(path, &["count"]), format!("must be 1 to 1e6 (got {count})"));
            }
            let lo = region_min.unwrap_or([0.0; 3]);
            let hi = region_max.unwrap_or(extent);
            if (0..3).any(|a| hi[a] <= lo[a]) {
                return err(pi(path, &["region_max"]), "must exceed region_min on every axis");
            }
            let mut rng = SplitMix64(*seed);
            let mut v = Vec::new();
            for _ in 0..*count {
                // A random direction, and a centre so that the whole fiber lies inside the region.
                let z = 2.0 * rng.unit() - 1.0;
                let th = 2.0 * std::f64::consts::PI * rng.unit();
                let rr = (1.0 - z * z).sqrt();
                let dir = [rr * th.cos(), rr * th.sin(), z];
                let mut start = [0.0; 3];
                for a in 0..3 {
                    let span = dir[a] * length;
                    let (mn, mx) = (lo[a] - span.min(0.0), hi[a] - span.max(0.0));
                    if mx < mn {
                        return err(pi(path, &["length"]), "fibers are longer than the region is wide");
                    }
                    start[a] = mn + (mx - mn) * rng.unit();
                }
                v.push(make(line(start, dir, *length, n), &[], &[], material)?);
            }
            v
        }
    };
    Ok(out)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// A tiny, portable, seeded generator for the fiber generators (SplitMix64).
struct SplitMix64(u64);
impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Check a scene and build its parameters. `default_name` is used when `scene.name` is absent.
pub fn build(s: &Scene, default_name: &str) -> Result<Built, Invalid> {
    // Grid and memory first: later checks voxelize the grid.
    let g = grid(&s.domain)?;
    let extent = [
        g.n[0] as f64 * g.dx as f64,
        g.n[1] as f64 * g.dx as f64,
        g.n[2] as f64 * g.dx as f64,
    ];
    let cells = g.n[0].saturating_mul(g.n[1]).saturating_mul(g.n[2]);

    // Fluid.
    positive(s.fluid.density, p(&["fluid", "density"]))?;
    if !(s.fluid.viscosity >= 0.0 && s.fluid.viscosity.is_finite()) {
        return err(
            p(&["fluid", "viscosity"]),
            format!("must be ≥ 0 (got {})", s.fluid.viscosity),
        );
    }
    finite3(s.fluid.body_acceleration, p(&["fluid", "body_acceleration"]))?;
    let oscillation = match &s.fluid.oscillation {
        Some(o) => {
            finite3(o.amplitude, p(&["fluid", "oscillation", "amplitude"]))?;
            positive(o.period, p(&["fluid", "oscillation", "period"]))?;
            Some((o.amplitude, o.period))
        }
        None => None,
    };

    // Solver.
    let sv = &s.solver;
    positive(sv.tolerance, p(&["solver", "tolerance"]))?;
    if sv.max_iterations < 1 {
        return err(
            p(&["solver", "max_iterations"]),
            format!("must be ≥ 1 (got {})", sv.max_iterations),
        );
    }
    if !(sv.sor_omega > 0.0 && sv.sor_omega < 2.0) {
        return err(
            p(&["solver", "sor_omega"]),
            format!("must be in (0, 2) (got {})", sv.sor_omega),
        );
    }
    positive(sv.viscosity_tolerance, p(&["solver", "viscosity_tolerance"]))?;
    if sv.viscosity_max_iterations < 1 {
        return err(
            p(&["solver", "viscosity_max_iterations"]),
            format!("must be ≥ 1 (got {})", sv.viscosity_max_iterations),
        );
    }
    non_negative(sv.max_cfl, p(&["solver", "max_cfl"]))?;
    positive(sv.blowup_speed, p(&["solver", "blowup_speed"]))?;

    // Time.
    positive(s.time.dt, p(&["time", "dt"]))?;
    positive(s.time.end, p(&["time", "end"]))?;
    positive(s.time.fps, p(&["time", "fps"]))?;
    let steps_per_frame = ((1.0 / (s.time.fps * s.time.dt)).round() as u64).max(1);
    let total_steps = (s.time.end / s.time.dt).round() as u64;
    if total_steps == 0 {
        return err(p(&["time", "end"]), format!("shorter than one step dt = {}", s.time.dt));
    }
    if total_steps > 100_000_000 {
        return err(
            p(&["time", "dt"]),
            format!("{total_steps} steps to reach time.end is too many"),
        );
    }
    let frames = total_steps / steps_per_frame + 1;

    // Output.
    if s.output.video_size.iter().any(|&v| !(16..=8192).contains(&v)) {
        return err(
            p(&["output", "video_size"]),
            format!("must be 16 to 8192 pixels (got {:?})", s.output.video_size),
        );
    }

    // Boundaries and obstacles.
    let bc = boundaries(&s.boundaries)?;
    let mut obstacles = Vec::new();
    for (i, o) in s.obstacles.iter().enumerate() {
        obstacles.push(obstacle(o, &[Seg::Key("obstacles".into()), Seg::Index(i)])?);
    }

    // Fibers.
    let mut fibers = Vec::new();
    let mut made_per_spec = Vec::new();
    for (i, f) in s.fibers.iter().enumerate() {
        let path = vec![Seg::Key("fibers".into()), Seg::Index(i)];
        let made = fibers_of(f, &path, extent)?;
        made_per_spec.push(made.len());
        for fiber in made {
            for (q, x) in fiber.positions.iter().enumerate() {
                let tol = 1e-9 * extent.iter().cloned().fold(0.0, f64::max);
                if (0..3).any(|a| x[a] < -tol || x[a] > extent[a] + tol) {
                    return err(
                        path,
                        format!(
                            "fiber outside the domain: particle {q} at ({:.4}, {:.4}, {:.4}) m is outside [0, {:.4}] × [0, {:.4}] × [0, {:.4}] m",
                            x[0], x[1], x[2], extent[0], extent[1], extent[2]
                        ),
                    );
                }
                if let Some(o) = obstacles.iter().position(|ob| ob.signed_distance(f32x3(*x)) < -1e-6) {
                    return err(
                        path,
                        format!(
                            "particle {q} at ({:.4}, {:.4}, {:.4}) m is inside obstacles[{o}]",
                            x[0], x[1], x[2]
                        ),
                    );
                }
            }
            fibers.push(fiber);
        }
    }
    let fd = &s.fiber_dynamics;
    finite3(fd.gravity, p(&["fiber_dynamics", "gravity"]))?;
    non_negative(fd.penalty_stiffness, p(&["fiber_dynamics", "penalty_stiffness"]))?;
    if !(1..=10_000).contains(&fd.substeps) {
        return err(
            p(&["fiber_dynamics", "substeps"]),
            format!("must be 1 to 10000 (got {})", fd.substeps),
        );
    }
    let mut fiber_set = FiberSet::new();
    {
        let mut f = 0;
        for (i, &n_made) in made_per_spec.iter().enumerate() {
            let path = vec![Seg::Key("fibers".into()), Seg::Index(i)];
            for fi in &fibers[f..f + n_made] {
                let pts: Vec<[f32; 3]> = fi.positions.iter().map(|&x| f32x3(x)).collect();
                let m = core_material(&fi.material, fi.linear_density, s.coupling.kernel);
                let id = fiber_set
                    .add_fiber(&pts, m)
                    .map_err(|e| Invalid::new(path.clone(), e.to_string()))?;
                for &q in &fi.pinned {
                    fiber_set
                        .pin(id, q)
                        .map_err(|e| Invalid::new(path.clone(), e.to_string()))?;
                }
                for (q, d) in &fi.drives {
                    fiber_set
                        .drive(id, *q, core_drive(d, fi.positions[*q], s.time.end))
                        .map_err(|e| Invalid::new(path.clone(), e.to_string()))?;
                }
            }
            f += n_made;
        }
    }

    // Tracers.
    if let Some(t) = &s.tracers {
        if !(0..=MAX_TRACERS).contains(&t.count) {
            return err(
                p(&["tracers", "count"]),
                format!("must be 0 to {MAX_TRACERS} (got {})", t.count),
            );
        }
        match (t.source, t.region_min, t.region_max) {
            (TracerSourceKind::Region, Some(lo), Some(hi)) => {
                finite3(lo, p(&["tracers", "region_min"]))?;
                finite3(hi, p(&["tracers", "region_max"]))?;
                if (0..3).any(|a| hi[a].partial_cmp(&lo[a]) != Some(std::cmp::Ordering::Greater)) {
                    return err(p(&["tracers", "region_max"]), "must exceed region_min on every axis");
                }
            }
            (TracerSourceKind::Region, _, _) => {
                return err(
                    p(&["tracers", "source"]),
                    "source \"region\" needs `region_min` and `region_max`",
                );
            }
            (_, None, None) => {}
            _ => {
                return err(
                    p(&["tracers", "source"]),
                    "`region_min`/`region_max` need source = \"region\"",
                )
            }
        }
    }

    // Memory: the grid, the fibers and the tracers against what the machine has.
    let particles: usize = fibers.iter().map(|f| f.positions.len()).sum();
    let tracers = s.tracers.as_ref().map_or(0, |t| t.count as usize);
    let memory_bytes = cells
        .saturating_mul(BYTES_PER_CELL)
        .saturating_add(particles * BYTES_PER_PARTICLE)
        .saturating_add(tracers * BYTES_PER_TRACER);
    let avail = available_memory();
    if memory_bytes > avail / 10 * 8 {
        return err(
            p(&["domain"]),
            format!(
                "grid too large for memory: {}×{}×{} cells need about {}, more than 80% of the {} available",
                g.n[0],
                g.n[1],
                g.n[2],
                human_bytes(memory_bytes),
                human_bytes(avail)
            ),
        );
    }

    let flags = CellFlags::from_obstacles(g, &obstacles);
    if flags.fluid_cells() == 0 {
        return err(
            p(&["obstacles"]),
            "the obstacles fill the whole domain: no fluid cell is left",
        );
    }

    let mut params = SimParams::new(g);
    params.boundaries = bc;
    params.obstacles = obstacles;
    params.fluid.density = s.fluid.density as f32;
    params.fluid.viscosity = s.fluid.viscosity as f32;
    params.fluid.body_acceleration = f32x3(s.fluid.body_acceleration);
    params.fluid.advection = match sv.advection {
        Advection::SemiLagrangian => AdvectionScheme::SemiLagrangian,
        Advection::Maccormack => AdvectionScheme::MacCormack,
        Advection::Bfecc => AdvectionScheme::Bfecc,
        Advection::FosterMetaxas => AdvectionScheme::FosterMetaxas,
        Advection::None => AdvectionScheme::None,
    };
    params.fluid.pressure.solver = pressure_solver(sv.pressure);
    params.fluid.pressure.tolerance = sv.tolerance;
    params.fluid.pressure.max_iterations = sv.max_iterations as usize;
    params.fluid.pressure.sor_omega = sv.sor_omega as f32;
    params.fluid.viscosity_solver.tolerance = sv.viscosity_tolerance;
    params.fluid.viscosity_solver.max_iterations = sv.viscosity_max_iterations as usize;
    params.coupling = CouplingParams {
        mode: match s.coupling.mode {
            CouplingModeKind::TwoWay => CouplingMode::TwoWay,
            CouplingModeKind::OneWay => CouplingMode::OneWay,
            CouplingModeKind::Off => CouplingMode::Off,
        },
        integration: match s.coupling.integration {
            DragIntegrationKind::Exponential => DragIntegration::Exponential,
            DragIntegrationKind::Explicit => DragIntegration::Explicit,
        },
    };
    params.fibers = FiberParams {
        gravity: f32x3(fd.gravity),
        buoyancy: fd.buoyancy,
        penalty_stiffness: fd.penalty_stiffness as f32,
        integrator: match fd.integrator {
            Integrator::Implicit => FiberIntegrator::ImplicitEuler,
            Integrator::Explicit => FiberIntegrator::SymplecticEuler {
                substeps: fd.substeps as u32,
            },
        },
    };
    if let Some(t) = &s.tracers {
        params.tracers = TracerParams {
            count: t.count as usize,
            seed: t.seed,
            integrator: match t.integrator {
                TracerIntegrator::Rk2 => CoreTracerIntegrator::Rk2,
                TracerIntegrator::Rk3 => CoreTracerIntegrator::Rk3,
            },
            source: match t.source {
                TracerSourceKind::Auto => TracerSource::Auto,
                TracerSourceKind::Interior => TracerSource::Interior,
                TracerSourceKind::Region => TracerSource::Region {
                    min: f32x3(t.region_min.unwrap_or([0.0; 3])),
                    max: f32x3(t.region_max.unwrap_or(extent)),
                },
            },
        };
    }
    params.max_cfl = sv.max_cfl as f32;
    params.blowup_speed = sv.blowup_speed as f32;
    params.validate().map_err(|e| Invalid::new(vec![], e.to_string()))?;

    Ok(Built {
        name: s.scene.name.clone().unwrap_or_else(|| default_name.to_string()),
        description: s.scene.description.clone().unwrap_or_default(),
        params,
        dt: s.time.dt,
        end: s.time.end,
        fps: s.time.fps,
        steps_per_frame,
        frames,
        base_acceleration: s.fluid.body_acceleration,
        oscillation,
        fibers,
        fiber_set,
        tracers: s.tracers.clone(),
        output: s.output.clone(),
        memory_bytes,
    })
}

/// The core's solver enum for a scene's solver name.
pub fn pressure_solver(k: PressureSolverKind) -> PressureSolver {
    match k {
        PressureSolverKind::Mgpcg => PressureSolver::Mgpcg,
        PressureSolverKind::Pcg => PressureSolver::Pcg,
        PressureSolverKind::Relaxation => PressureSolver::Relaxation,
    }
}
