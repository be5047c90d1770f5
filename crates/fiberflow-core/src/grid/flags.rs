//! Domain boundaries, static obstacles and the cell flags derived from them.
//!
//! Each of the six domain faces carries one [`Boundary`]. Obstacles are voxelized onto cells:
//! a cell is solid when its centre lies inside an obstacle. A face is *fixed* when its normal
//! velocity is prescribed (walls, inflow, any face touching a solid cell); fixed faces are never
//! touched by the pressure projection. Outflow faces are open: the pressure outside is 0 Pa
//! (Dirichlet), so the projection decides their velocity. Periodic faces wrap to the opposite side.

use super::boundary_values::{FaceValues, VelocityTable};
use super::mac::GridDims;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The six domain faces, indexed `2·axis + side` (side 0 = low, 1 = high).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Face {
    /// The face at x = 0.
    XMin = 0,
    /// The face at x = Lx.
    XMax = 1,
    /// The face at y = 0.
    YMin = 2,
    /// The face at y = Ly.
    YMax = 3,
    /// The face at z = 0.
    ZMin = 4,
    /// The face at z = Lz.
    ZMax = 5,
}

impl Face {
    /// The six faces in index order.
    pub const ALL: [Face; 6] = [Face::XMin, Face::XMax, Face::YMin, Face::YMax, Face::ZMin, Face::ZMax];
    /// The axis normal to the face (0, 1, 2).
    pub fn axis(self) -> usize {
        self as usize / 2
    }
    /// The side: 0 low, 1 high.
    pub fn side(self) -> usize {
        self as usize % 2
    }
    /// The face's name in the scene format (`x_min`, …).
    pub fn name(self) -> &'static str {
        ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"][self as usize]
    }
    /// The face called `name` (`"x_min"` … `"z_max"`).
    pub fn parse(name: &str) -> crate::SimResult<Face> {
        Face::ALL.into_iter().find(|f| f.name() == name).ok_or_else(|| {
            crate::SimError::InvalidParameter(format!(
                "unknown face {name:?} (one of x_min, x_max, y_min, y_max, z_min, z_max)"
            ))
        })
    }
}

/// Shape of an inflow's normal-velocity profile over its face.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum InflowProfile {
    /// The same speed over the whole face.
    #[default]
    Uniform,
    /// `speed·16·s(1−s)·t(1−t)` in the face's normalized coordinates: peak `speed` at the centre,
    /// zero at the edges (a duct-like profile).
    Parabolic,
    /// `speed` inside a disk of `radius` (m) around `center` (world metres, projected onto the
    /// face); the rest of the face is a no-slip wall — a localized source such as a smoke nozzle.
    Disk {
        /// Centre (m).
        center: [f32; 3],
        /// Radius (m).
        radius: f32,
    },
}

/// The condition on one domain face.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum Boundary {
    /// Zero velocity at the wall.
    #[default]
    NoSlip,
    /// Zero normal velocity, zero shear stress.
    FreeSlip,
    /// Zero normal velocity, prescribed tangential wall velocity (m/s), e.g. a cavity lid.
    /// The component along the face normal is ignored.
    MovingWall {
        /// Tangential wall velocity (m/s).
        velocity: [f32; 3],
    },
    /// Prescribed normal velocity *into* the domain (m/s, > 0) with a profile; no-slip tangentially.
    Inflow {
        /// Inflow speed (m/s) into the domain.
        speed: f32,
        /// How the speed varies over the face.
        profile: InflowProfile,
    },
    /// Open face: pressure 0 Pa outside, zero-gradient velocity.
    Outflow,
    /// Wraps to the opposite face; both faces of an axis must be periodic.
    Periodic,
    /// A full prescribed velocity (m/s, normal and tangential): `velocity` times the profile's
    /// shape (1 for uniform, `16·s(1−s)·t(1−t)` for parabolic, 1 inside the disk and 0 outside),
    /// or, with a `table`, the table's value at the point (velocity and profile unused).
    /// The normal component is the projection's Neumann data, the tangential ones the
    /// viscosity's Dirichlet data. `values`, when set at run time, replaces both point by
    /// point (see [`FaceValues`]); it is derived state and never serialized.
    Velocity {
        /// The velocity (m/s) the profile's shape scales.
        velocity: [f32; 3],
        /// The shape over the face.
        profile: InflowProfile,
        /// Measured values on the face's in-plane grid, instead of velocity and profile.
        #[serde(default)]
        table: Option<Box<VelocityTable>>,
        /// Point values set at run time (derived state, never serialized).
        #[serde(skip)]
        values: Option<Arc<FaceValues>>,
    },
}

impl Boundary {
    /// Whether the normal velocity on this face is prescribed (not decided by the projection).
    pub fn fixes_normal(&self) -> bool {
        !matches!(self, Boundary::Outflow | Boundary::Periodic)
    }
    /// Whether this face may prescribe a non-zero normal velocity (a flux through the face).
    pub fn prescribes_inflow(&self) -> bool {
        matches!(self, Boundary::Inflow { .. } | Boundary::Velocity { .. })
    }
    /// Whether tangential velocity is no-slip-like (ghost value mirrors to the wall velocity).
    pub fn is_no_slip(&self) -> bool {
        matches!(
            self,
            Boundary::NoSlip | Boundary::MovingWall { .. } | Boundary::Inflow { .. } | Boundary::Velocity { .. }
        )
    }
}

/// Boundaries of the six faces, indexed by [`Face`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct DomainBoundaries {
    /// The condition on each face, in [`Face`] order.
    pub faces: [Boundary; 6],
}

impl DomainBoundaries {
    /// All six faces no-slip walls.
    pub fn closed() -> Self {
        Self::default()
    }
    /// The condition on face `f`.
    pub fn get(&self, f: Face) -> &Boundary {
        &self.faces[f as usize]
    }
    /// Set the condition on face `f`.
    pub fn set(&mut self, f: Face, b: Boundary) -> &mut Self {
        self.faces[f as usize] = b;
        self
    }
    /// Whether `axis` is periodic.
    pub fn periodic(&self, axis: usize) -> bool {
        matches!(self.faces[2 * axis], Boundary::Periodic)
    }
    /// Which axes are periodic.
    pub fn periodic_axes(&self) -> [bool; 3] {
        [self.periodic(0), self.periodic(1), self.periodic(2)]
    }
    /// Whether any face is open (outflow), i.e. the pressure has a Dirichlet boundary.
    pub fn has_open_face(&self) -> bool {
        self.faces.iter().any(|b| matches!(b, Boundary::Outflow))
    }
    /// Prescribed velocity component `comp` (m/s) on boundary face `f` at world position `pos`
    /// for a fixed-normal boundary. For the normal component this is the inflow (signed so that
    /// it points into the domain) or 0; for tangential components the wall velocity.
    pub fn wall_velocity(&self, f: Face, comp: usize, pos: [f32; 3], extent: [f32; 3]) -> f32 {
        let axis = f.axis();
        match self.get(f) {
            Boundary::MovingWall { velocity } if comp != axis => velocity[comp],
            Boundary::Inflow { speed, profile } if comp == axis => {
                let sign = if f.side() == 0 { 1.0 } else { -1.0 };
                let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
                let s = (pos[a1] / extent[a1]).clamp(0.0, 1.0);
                let t = (pos[a2] / extent[a2]).clamp(0.0, 1.0);
                let mag = match profile {
                    InflowProfile::Uniform => *speed,
                    InflowProfile::Parabolic => speed * 16.0 * s * (1.0 - s) * t * (1.0 - t),
                    InflowProfile::Disk { center, radius } => {
                        let d1 = pos[a1] - center[a1];
                        let d2 = pos[a2] - center[a2];
                        if d1 * d1 + d2 * d2 <= radius * radius {
                            *speed
                        } else {
                            0.0
                        }
                    }
                };
                sign * mag
            }
            Boundary::Velocity { values: Some(v), .. } => v.at(comp, pos),
            Boundary::Velocity { table: Some(tb), .. } => tb.at(pos[(axis + 1) % 3], pos[(axis + 2) % 3])[comp],
            Boundary::Velocity { velocity, profile, .. } => {
                let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
                let s = (pos[a1] / extent[a1]).clamp(0.0, 1.0);
                let t = (pos[a2] / extent[a2]).clamp(0.0, 1.0);
                let shape = match profile {
                    InflowProfile::Uniform => 1.0,
                    InflowProfile::Parabolic => 16.0 * s * (1.0 - s) * t * (1.0 - t),
                    InflowProfile::Disk { center, radius } => {
                        let d1 = pos[a1] - center[a1];
                        let d2 = pos[a2] - center[a2];
                        f32::from(u8::from(d1 * d1 + d2 * d2 <= radius * radius))
                    }
                };
                velocity[comp] * shape
            }
            _ => 0.0,
        }
    }
}

/// A static solid obstacle (world metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Obstacle {
    /// Axis-aligned box `[min, max]`.
    Box {
        /// Lower corner (m).
        min: [f32; 3],
        /// Upper corner (m).
        max: [f32; 3],
    },
    /// Sphere.
    Sphere {
        /// Centre (m).
        center: [f32; 3],
        /// Radius (m).
        radius: f32,
    },
}

impl Obstacle {
    /// Whether a point lies inside (boundary included).
    pub fn contains(&self, p: [f32; 3]) -> bool {
        match self {
            Obstacle::Box { min, max } => (0..3).all(|a| p[a] >= min[a] && p[a] <= max[a]),
            Obstacle::Sphere { center, radius } => {
                let d: f32 = (0..3).map(|a| (p[a] - center[a]).powi(2)).sum();
                d <= radius * radius
            }
        }
    }
    /// Signed distance (m), negative inside; exact for spheres, exact outside boxes.
    pub fn signed_distance(&self, p: [f32; 3]) -> f32 {
        match self {
            Obstacle::Sphere { center, radius } => {
                (0..3).map(|a| (p[a] - center[a]).powi(2)).sum::<f32>().sqrt() - radius
            }
            Obstacle::Box { min, max } => {
                let mut outside = 0.0f32;
                let mut inside = f32::NEG_INFINITY;
                for a in 0..3 {
                    let c = 0.5 * (min[a] + max[a]);
                    let h = 0.5 * (max[a] - min[a]);
                    let q = (p[a] - c).abs() - h;
                    outside += q.max(0.0).powi(2);
                    inside = inside.max(q);
                }
                outside.sqrt() + inside.min(0.0)
            }
        }
    }
    /// Outward unit normal at (or near) `p`, by central differences of the signed distance.
    pub fn normal(&self, p: [f32; 3]) -> [f32; 3] {
        let h = 1e-4f32;
        let mut n = [0.0f32; 3];
        for a in 0..3 {
            let mut q1 = p;
            let mut q0 = p;
            q1[a] += h;
            q0[a] -= h;
            n[a] = self.signed_distance(q1) - self.signed_distance(q0);
        }
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-20);
        [n[0] / l, n[1] / l, n[2] / l]
    }
}

/// Per-cell solid flags (1 = solid obstacle, 0 = fluid), indexed like the pressure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellFlags {
    /// The grid.
    pub dims: GridDims,
    /// One byte per cell.
    pub solid: Vec<u8>,
}

impl CellFlags {
    /// All cells fluid.
    pub fn all_fluid(dims: GridDims) -> Self {
        Self {
            dims,
            solid: vec![0; dims.cells()],
        }
    }
    /// Voxelize obstacles: a cell is solid when its centre is inside one.
    pub fn from_obstacles(dims: GridDims, obstacles: &[Obstacle]) -> Self {
        let mut f = Self::all_fluid(dims);
        for k in 0..dims.nz() {
            for j in 0..dims.ny() {
                for i in 0..dims.nx() {
                    let p = dims.cell_pos(i, j, k);
                    if obstacles.iter().any(|o| o.contains(p)) {
                        f.solid[dims.cell(i, j, k)] = 1;
                    }
                }
            }
        }
        f
    }
    #[inline]
    /// Whether cell `(i, j, k)` is solid.
    pub fn is_solid(&self, i: usize, j: usize, k: usize) -> bool {
        self.solid[self.dims.cell(i, j, k)] != 0
    }
    /// Number of fluid cells.
    pub fn fluid_cells(&self) -> usize {
        self.solid.iter().filter(|&&s| s == 0).count()
    }
}

/// Per-face classification used by boundary enforcement and the projection.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceMasks {
    /// `fixed[axis][face] = 1` when that face's normal velocity is prescribed.
    pub fixed: [Vec<u8>; 3],
    /// The indices of the fixed faces of each component, in increasing order (boundary
    /// enforcement visits only these).
    pub fixed_list: [Vec<u32>; 3],
}

impl FaceMasks {
    /// The masks of `flags` under the boundaries `bc`.
    pub fn build(flags: &CellFlags, bc: &DomainBoundaries) -> Self {
        let dims = flags.dims;
        let n = dims.n;
        let mk = |axis: usize| {
            let s = dims.face_shape(axis);
            let mut m = vec![0u8; dims.faces(axis)];
            for k in 0..s[2] {
                for j in 0..s[1] {
                    for i in 0..s[0] {
                        let idx = [i, j, k];
                        let f = idx[axis];
                        let on_boundary = f == 0 || f == n[axis];
                        let mut fixed = false;
                        if on_boundary {
                            let face = Face::ALL[2 * axis + usize::from(f == n[axis])];
                            if bc.get(face).fixes_normal() {
                                fixed = true;
                            }
                        }
                        // Adjacent cells (wrapping on periodic axes, absent outside otherwise).
                        let mut lo = idx;
                        let mut hi = idx;
                        let periodic = bc.periodic(axis);
                        let lo_ok = if f == 0 {
                            if periodic {
                                lo[axis] = n[axis] - 1;
                                true
                            } else {
                                false
                            }
                        } else {
                            lo[axis] = f - 1;
                            true
                        };
                        let hi_ok = if f == n[axis] {
                            if periodic {
                                hi[axis] = 0;
                                true
                            } else {
                                false
                            }
                        } else {
                            true
                        };
                        if lo_ok && flags.is_solid(lo[0], lo[1], lo[2]) {
                            fixed = true;
                        }
                        if hi_ok && flags.is_solid(hi[0], hi[1], hi[2]) {
                            fixed = true;
                        }
                        m[dims.face(axis, i, j, k)] = u8::from(fixed);
                    }
                }
            }
            m
        };
        let fixed = [mk(0), mk(1), mk(2)];
        let fixed_list = std::array::from_fn(|a| {
            let m: &Vec<u8> = &fixed[a];
            m.iter()
                .enumerate()
                .filter(|(_, &f)| f != 0)
                .map(|(i, _)| u32::try_from(i).expect("fewer than 2³² faces"))
                .collect()
        });
        Self { fixed, fixed_list }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn box_signed_distance_is_exact_outside() {
        let o = Obstacle::Box {
            min: [0.0; 3],
            max: [1.0; 3],
        };
        assert!((o.signed_distance([2.0, 0.5, 0.5]) - 1.0).abs() < 1e-6);
        assert!((o.signed_distance([0.5, 0.5, 0.5]) + 0.5).abs() < 1e-6);
    }
}
