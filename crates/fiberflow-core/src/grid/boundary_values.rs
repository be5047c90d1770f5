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
//!
//! A [`VelocityTable`] is the other way to vary a face's velocity over the face: values given on
//! a tensor grid of the face's in-plane coordinates (a measured inlet profile), interpolated
//! bilinearly and held constant beyond the table's edges.

use super::flags::Face;
use super::mac::GridDims;
use serde::{Deserialize, Serialize};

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
    /// The grid the values belong to.
    pub dims: GridDims,
    /// The face they are on.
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

/// Velocities (m/s) on a tensor grid of a face's in-plane world coordinates `s` (along
/// `a1 = (b + 1) mod 3`) and `t` (along `a2 = (b + 2) mod 3`), `values[i + s.len()·j]` at
/// `(s[i], t[j])`; both coordinate lists strictly increasing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityTable {
    /// In-plane coordinates (m) along `a1`, increasing.
    pub s: Vec<f32>,
    /// In-plane coordinates (m) along `a2`, increasing.
    pub t: Vec<f32>,
    /// Velocity (m/s) at `(s[i], t[j])`, index `i + s.len()·j`.
    pub values: Vec<[f32; 3]>,
}

/// Bilinear weight position of `x` in the increasing list `xs`: the lower index and the weight of
/// the upper one, clamped to the ends.
fn bracket(xs: &[f32], x: f32) -> (usize, f32) {
    if xs.len() < 2 || x <= xs[0] {
        return (0, 0.0);
    }
    let last = xs.len() - 1;
    if x >= xs[last] {
        return (last - 1, 1.0);
    }
    let i = xs.partition_point(|&v| v <= x) - 1;
    (i, (x - xs[i]) / (xs[i + 1] - xs[i]))
}

impl VelocityTable {
    /// The table from rows `(s, t, u, v, w)` that cover every pair of their distinct `s` and `t`
    /// exactly once.
    pub fn from_rows(rows: &[[f64; 5]]) -> Result<Self, String> {
        let distinct = |c: usize| {
            let mut v: Vec<f64> = rows.iter().map(|r| r[c]).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let (s, t) = (distinct(0), distinct(1));
        if rows.is_empty() || s.len() * t.len() != rows.len() {
            return Err(format!(
                "the rows must cover a grid of their distinct coordinates once each ({} × {} points, {} rows)",
                s.len(),
                t.len(),
                rows.len()
            ));
        }
        let mut values = vec![None; rows.len()];
        for r in rows {
            let i = s.partition_point(|&x| x < r[0]);
            let j = t.partition_point(|&x| x < r[1]);
            let slot = &mut values[i + s.len() * j];
            if slot.is_some() {
                return Err(format!("the point ({}, {}) is given twice", r[0], r[1]));
            }
            *slot = Some([r[2] as f32, r[3] as f32, r[4] as f32]);
        }
        let table = Self {
            s: s.iter().map(|&x| x as f32).collect(),
            t: t.iter().map(|&x| x as f32).collect(),
            values: values.into_iter().map(|v| v.expect("every slot filled")).collect(),
        };
        table.validate()?;
        Ok(table)
    }

    /// Finite values, strictly increasing coordinates, one value per grid point.
    pub fn validate(&self) -> Result<(), String> {
        if self.s.is_empty() || self.t.is_empty() || self.values.len() != self.s.len() * self.t.len() {
            return Err(format!(
                "needs {} × {} values (got {})",
                self.s.len(),
                self.t.len(),
                self.values.len()
            ));
        }
        for xs in [&self.s, &self.t] {
            if xs.iter().any(|x| !x.is_finite()) || xs.windows(2).any(|w| w[1] <= w[0]) {
                return Err("the coordinates must be finite and distinct in f32".into());
            }
        }
        if self.values.iter().flatten().any(|x| !x.is_finite()) {
            return Err("the velocities must be finite".into());
        }
        Ok(())
    }

    /// The velocity (m/s) at in-plane coordinates `(s, t)`, bilinear inside, constant beyond.
    pub fn at(&self, s: f32, t: f32) -> [f32; 3] {
        let ((i, ws), (j, wt)) = (bracket(&self.s, s), bracket(&self.t, t));
        let n = self.s.len();
        let get = |di: usize, dj: usize| {
            let (ii, jj) = ((i + di).min(n - 1), (j + dj).min(self.t.len() - 1));
            self.values[ii + n * jj]
        };
        let (v00, v10, v01, v11) = (get(0, 0), get(1, 0), get(0, 1), get(1, 1));
        std::array::from_fn(|c| {
            let lo = v00[c] + ws * (v10[c] - v00[c]);
            let hi = v01[c] + ws * (v11[c] - v01[c]);
            lo + wt * (hi - lo)
        })
    }

    /// Largest speed (m/s) in the table.
    pub fn max_speed(&self) -> f32 {
        self.values
            .iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
            .fold(0.0, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table of a bilinear field reproduces it exactly inside and holds the edge value outside.
    #[test]
    fn a_velocity_table_interpolates_bilinear_fields_exactly() {
        let f = |s: f64, t: f64| [1.0 + 2.0 * s - t + 0.5 * s * t, -s, t];
        let mut rows = Vec::new();
        for &t in &[0.0, 0.5, 2.0] {
            for &s in &[1.0, 0.0, 0.25] {
                let v = f(s, t);
                rows.push([s, t, v[0], v[1], v[2]]);
            }
        }
        let tb = VelocityTable::from_rows(&rows).unwrap();
        assert_eq!(tb.s, [0.0, 0.25, 1.0]);
        for (s, t) in [(0.1f32, 0.3f32), (0.7, 1.9), (0.25, 0.5)] {
            let want = f(s as f64, t as f64);
            let got = tb.at(s, t);
            for c in 0..3 {
                assert!((got[c] as f64 - want[c]).abs() < 1e-5, "{s} {t}: {got:?} vs {want:?}");
            }
        }
        assert_eq!(tb.at(5.0, -1.0), tb.at(1.0, 0.0));
        assert!(VelocityTable::from_rows(&rows[1..]).is_err());
        let mut twice = rows.clone();
        twice[0] = twice[1];
        assert!(VelocityTable::from_rows(&twice).is_err());
    }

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
