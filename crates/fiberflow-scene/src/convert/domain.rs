//! The box, its faces and its obstacles: the grid resolved from two or three of `size`,
//! `resolution` and `dx` (cells cubic, counts checked without overflow), and the boundary and
//! obstacle tables as the core's [`Boundary`] and [`Obstacle`]. Ranges (finite velocities, positive
//! radii, periodic pairs) are the core's to check.

use super::{err, key, keys, single, single3};
use crate::format::{Boundaries, BoundarySpec, Domain, ObstacleSpec, ProfileKind};
use crate::{Invalid, Seg};
use fiberflow_core::grid::{Boundary, DomainBoundaries, GridDims, InflowProfile, Obstacle};

/// Most cells along one axis.
pub const MAX_CELLS_PER_AXIS: f64 = 1e6;

const AXES: [&str; 3] = ["x", "y", "z"];

fn size_key(a: usize) -> Vec<Seg> {
    vec![Seg::Key("domain".into()), Seg::Key("size".into()), Seg::Index(a)]
}

fn cells_per_axis(n: f64, a: usize, path: Vec<Seg>) -> Result<usize, Invalid> {
    if !(n >= 2.0) {
        return err(
            path,
            format!("grid too small: at least 2 cells per axis (got {n} along {})", AXES[a]),
        );
    }
    if n > MAX_CELLS_PER_AXIS {
        return err(path, format!("grid too large: {n} cells along {}", AXES[a]));
    }
    Ok(n as usize)
}

/// Resolve the grid from two or three of size, resolution, dx.
pub fn grid(d: &Domain) -> Result<GridDims, Invalid> {
    if let Some(size) = d.size {
        for (a, &s) in size.iter().enumerate() {
            if !(s > 0.0 && s.is_finite()) {
                return err(size_key(a), format!("must be > 0 (got {s})"));
            }
        }
    }
    if let Some(dx) = d.dx {
        if !(dx > 0.0 && dx.is_finite()) {
            return err(key(&["domain", "dx"]), format!("must be > 0 (got {dx})"));
        }
    }
    let mut n = [0usize; 3];
    if let Some(res) = d.resolution {
        for a in 0..3 {
            n[a] = cells_per_axis(res[a] as f64, a, key(&["domain", "resolution"]))?;
        }
    }
    let dx = match (d.size, d.resolution, d.dx) {
        (Some(size), Some(_), dx) => {
            let dxs: Vec<f64> = (0..3).map(|a| size[a] / n[a] as f64).collect();
            let dx0 = dxs[0];
            if dxs.iter().any(|&x| ((x - dx0) / dx0).abs() > 1e-6) {
                return err(
                    key(&["domain", "resolution"]),
                    format!("cells must be cubic: size/resolution differ per axis ({dxs:?} m)"),
                );
            }
            if let Some(dx) = dx {
                if ((dx - dx0) / dx0).abs() > 1e-6 {
                    return err(
                        key(&["domain", "dx"]),
                        format!("= {dx} disagrees with size/resolution = {dx0}"),
                    );
                }
            }
            single(dx0, key(&["domain", "size"]))?
        }
        (Some(size), None, Some(dx)) => {
            for a in 0..3 {
                let cells = size[a] / dx;
                let r = cells.round();
                if (cells - r).abs() > 1e-6 * cells.max(1.0) {
                    return err(
                        size_key(a),
                        format!("{} m is not a whole number of cells of dx = {dx} m", size[a]),
                    );
                }
                n[a] = cells_per_axis(r, a, key(&["domain", "dx"]))?;
            }
            single(dx, key(&["domain", "dx"]))?
        }
        (None, Some(_), Some(dx)) => single(dx, key(&["domain", "dx"]))?,
        _ => return err(key(&["domain"]), "give two of `size`, `resolution` and `dx`"),
    };
    Ok(GridDims::new(n[0], n[1], n[2], dx))
}

/// The key that made the grid spacing (for errors about `grid.dx`).
pub fn dx_key(d: &Domain) -> Vec<Seg> {
    if d.size.is_some() {
        key(&["domain", "size"])
    } else {
        key(&["domain", "dx"])
    }
}

/// The key that made the cell counts (for errors about `grid.n`).
pub fn n_key(d: &Domain) -> Vec<Seg> {
    if d.resolution.is_some() {
        key(&["domain", "resolution"])
    } else {
        key(&["domain", "size"])
    }
}

fn profile(
    kind: ProfileKind,
    center: &Option<[f64; 3]>,
    radius: &Option<f64>,
    path: &[Seg],
) -> Result<InflowProfile, Invalid> {
    Ok(match (kind, center, radius) {
        (ProfileKind::Disk, Some(c), Some(r)) => InflowProfile::Disk {
            center: single3(*c, keys(path, &["center"]))?,
            radius: single(*r, keys(path, &["radius"]))?,
        },
        (ProfileKind::Disk, None, _) => return err(keys(path, &["profile"]), "profile \"disk\" needs `center`"),
        (ProfileKind::Disk, _, None) => return err(keys(path, &["profile"]), "profile \"disk\" needs `radius`"),
        (_, Some(_), _) | (_, _, Some(_)) => {
            return err(
                keys(path, &["profile"]),
                "`center` and `radius` need profile = \"disk\"",
            )
        }
        (ProfileKind::Parabolic, None, None) => InflowProfile::Parabolic,
        (ProfileKind::Uniform, None, None) => InflowProfile::Uniform,
    })
}

pub(crate) fn boundary(spec: &BoundarySpec, path: &[Seg]) -> Result<Boundary, Invalid> {
    Ok(match spec {
        BoundarySpec::NoSlip => Boundary::NoSlip,
        BoundarySpec::FreeSlip => Boundary::FreeSlip,
        BoundarySpec::MovingWall { velocity } => Boundary::MovingWall {
            velocity: single3(*velocity, keys(path, &["velocity"]))?,
        },
        BoundarySpec::Inflow {
            speed,
            profile: kind,
            center,
            radius,
        } => Boundary::Inflow {
            profile: profile(*kind, center, radius, path)?,
            speed: single(*speed, keys(path, &["speed"]))?,
        },
        BoundarySpec::Velocity {
            velocity,
            table,
            profile: kind,
            center,
            radius,
        } => {
            let profile = profile(*kind, center, radius, path)?;
            match (velocity, table) {
                (Some(v), None) => Boundary::Velocity {
                    profile,
                    velocity: single3(*v, keys(path, &["velocity"]))?,
                    table: None,
                    values: None,
                },
                (None, Some(file)) if profile == InflowProfile::Uniform => Boundary::Velocity {
                    profile,
                    velocity: [0.0; 3],
                    table: Some(Box::new(super::velocity_table::read(file, face_axis(path), path)?)),
                    values: None,
                },
                (None, Some(_)) => return err(keys(path, &["profile"]), "a `table` takes no `profile`"),
                _ => return err(path.to_vec(), "a \"velocity\" face needs either `velocity` or `table`"),
            }
        }
        BoundarySpec::Outflow => Boundary::Outflow,
        BoundarySpec::Periodic => Boundary::Periodic,
    })
}

/// The normal axis of the face whose key ends `path` (`boundaries.y_min` → 1).
fn face_axis(path: &[Seg]) -> usize {
    match path.last() {
        Some(Seg::Key(k)) if k.starts_with('y') => 1,
        Some(Seg::Key(k)) if k.starts_with('z') => 2,
        _ => 0,
    }
}

/// The six faces; faces not given are no-slip walls.
pub fn boundaries(b: &Boundaries) -> Result<DomainBoundaries, Invalid> {
    let mut out = DomainBoundaries::closed();
    for (f, (name, spec)) in b.faces().iter().enumerate() {
        if let Some(spec) = spec {
            out.faces[f] = boundary(spec, &key(&["boundaries", name]))?;
        }
    }
    Ok(out)
}

/// One obstacle table as the core's obstacle.
pub fn obstacle(o: &ObstacleSpec, path: &[Seg]) -> Result<Obstacle, Invalid> {
    Ok(match o {
        ObstacleSpec::Box { min, max } => Obstacle::Box {
            min: single3(*min, keys(path, &["min"]))?,
            max: single3(*max, keys(path, &["max"]))?,
        },
        ObstacleSpec::Sphere { center, radius } => Obstacle::Sphere {
            center: single3(*center, keys(path, &["center"]))?,
            radius: single(*radius, keys(path, &["radius"]))?,
        },
    })
}
