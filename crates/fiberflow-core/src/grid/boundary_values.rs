//! Velocities prescribed point by point on one domain face (a `"velocity"` face whose values vary
//! over the face and in time).
//!
//! A face of axis `b` carries, for each velocity component `c`, one value per *boundary point* of
//! that component: the points of the wall plane (`x_b = 0` or `L_b`) at the in-plane positions of
//! the component's MAC faces. For the normal component (`c = b`) these are the boundary faces
//! themselves, `n_{a1} × n_{a2}` of them at cell-centred in-plane positions: the projection's
//! Neumann data. For a tangential component they are the wall points beside the interior faces of
//! that component (node-aligned along `c`, `n_c + 1` of them): the Dirichlet data of the
//! viscosity's ghost values `u_ghost = 2 u_wall − u_inside`. Points are ordered with the first
//! in-plane axis `a1 = (b + 1) mod 3` fastest, then `a2 = (b + 2) mod 3`; the three components'
//! lists follow each other (u, v, w) in [`face_points`].

use super::flags::Face;
use super::mac::GridDims;

/// In-plane point counts `[along a1, along a2]` of component `comp` on `face`.
pub fn plane_shape(dims: &GridDims, face: Face, comp: usize) -> [usize; 2] {
    let b = face.axis();
    let s = dims.face_shape(comp);
    let (a1, a2) = ((b + 1) % 3, (b + 2) % 3);
    [s[a1], s[a2]]
}

/// World position (m) of boundary point `(p, q)` of component `comp` on `face`.
fn point(dims: &GridDims, face: Face, comp: usize, p: usize, q: usize) -> [f32; 3] {
    let b = face.axis();
    let (a1, a2) = ((b + 1) % 3, (b + 2) % 3);
    let mut x = [0.0f32; 3];
    x[b] = if face.side() == 0 {
        0.0
    } else {
        dims.n[b] as f32 * dims.dx
    };
    for (a, i) in [(a1, p), (a2, q)] {
        let offset = if a == comp { 0.0 } else { 0.5 };
        x[a] = (i as f32 + offset) * dims.dx;
    }
    x
}

/// The boundary points (m) of u, v and w on `face`, concatenated in that order, and the number
/// of points of each component.
pub fn face_points(dims: &GridDims, face: Face) -> (Vec<[f32; 3]>, [usize; 3]) {
    let mut pts = Vec::new();
    let mut counts = [0usize; 3];
    for (comp, count) in counts.iter_mut().enumerate() {
        let [n1, n2] = plane_shape(dims, face, comp);
        for q in 0..n2 {
            for p in 0..n1 {
                pts.push(point(dims, face, comp, p, q));
            }
        }
        *count = n1 * n2;
    }
    (pts, counts)
}

/// The prescribed velocity of one face at its boundary points, per component.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceValues {
    pub dims: GridDims,
    pub face: Face,
    /// `c[comp][p + n1·q]` (m/s) at the points of [`face_points`].
    pub c: [Vec<f32>; 3],
}

impl FaceValues {
    /// From one velocity row per point of [`face_points`] (m/s): component `c` is taken from the
    /// rows of component `c`'s points. `None` when the row count does not match.
    pub fn from_rows(dims: GridDims, face: Face, rows: &[[f32; 3]]) -> Option<Self> {
        let (_, counts) = face_points(&dims, face);
        if rows.len() != counts.iter().sum::<usize>() {
            return None;
        }
        let mut start = 0;
        let c = std::array::from_fn(|comp| {
            let part = rows[start..start + counts[comp]].iter().map(|r| r[comp]).collect();
            start += counts[comp];
            part
        });
        Some(Self { dims, face, c })
    }

    /// The value of component `comp` at the boundary point nearest `pos` (m): the lookup the
    /// boundary stages use with the position of the face they set or the interior face beside
    /// the wall.
    pub fn at(&self, comp: usize, pos: [f32; 3]) -> f32 {
        let b = self.face.axis();
        let (a1, a2) = ((b + 1) % 3, (b + 2) % 3);
        let [n1, n2] = plane_shape(&self.dims, self.face, comp);
        let index = |a: usize, len: usize| {
            let offset = if a == comp { 0.0 } else { 0.5 };
            let x = (pos[a] / self.dims.dx - offset).round();
            (x.max(0.0) as usize).min(len - 1)
        };
        self.c[comp][index(a1, n1) + n1 * index(a2, n2)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each component's points sit on the wall plane at that component's MAC in-plane positions,
    /// and a lookup from a face position returns the value stored at its point.
    #[test]
    fn boundary_points_follow_the_mac_convention_and_look_up_exactly() {
        let d = GridDims::new(3, 4, 5, 0.5);
        let (pts, counts) = face_points(&d, Face::YMax);
        // y faces: u has (nz, nx+1) = 5·4 points, v 5·3, w 6·3.
        assert_eq!(counts, [20, 15, 18]);
        assert!(pts.iter().all(|x| x[1] == 2.0));
        // First u point: z = 0.25 (cell centre), x = 0 (node).
        assert_eq!(pts[0], [0.0, 2.0, 0.25]);
        assert_eq!(pts[20], [0.25, 2.0, 0.25]);
        let rows: Vec<[f32; 3]> = pts.iter().map(|x| [x[0] + 10.0 * x[2], -x[2], x[0] * x[2]]).collect();
        let v = FaceValues::from_rows(d, Face::YMax, &rows).unwrap();
        // The interior u face (i = 2, j = 3, k = 4) beside the wall: x = 1.0, z = 2.25.
        let p = d.face_pos(0, 2, 3, 4);
        assert_eq!(v.at(0, p), 1.0 + 22.5);
        assert_eq!(v.at(1, d.face_pos(1, 1, 4, 2)), -1.25);
        assert_eq!(v.at(2, d.face_pos(2, 0, 3, 5)), 0.25 * 2.5);
        assert!(FaceValues::from_rows(d, Face::YMax, &rows[1..]).is_none());
    }
}
