//! The fluid's force and torque on each fiber, and the drag and lift coefficients of a body in a
//! uniform stream.
//!
//! The coupling stages hand every particle the impulse `J_p` (N·s) the fluid gave it over a
//! (sub)step `dt` (drag impulses, or the opposite of what the immersed-boundary forcing spread).
//! The force on fiber `f` is `F = Σ_p J_p / dt` and its torque about the centroid `c` of its
//! particles `T = Σ_p (x_p − c) × J_p / dt` (N·m). The force is the momentum the fluid (and the
//! walls under the fiber's stencil) lost to the fiber per unit time.
//!
//! For a cylinder of diameter `D` and span `s` in a stream of speed `U` along `ê_U`, the drag and
//! lift coefficients are `C_D = 2 F·ê_U / (ρU²Ds)` and `C_L = 2 F·ê_L / (ρU²Ds)` with the lift
//! direction `ê_L = ê_a × ê_U` (`ê_a` the cylinder's axis): for a stream along x past a cylinder
//! along z, the lift is along y.

use crate::fibers::FiberSet;

/// Per fiber, the force `Σ J_p / dt` (N) and the torque `Σ (x_p − c) × J_p / dt` (N·m) about the
/// centroid of its particles; both empty when `impulse` is not sized to the particles (e.g. before
/// the first step). `exact`, when it has one entry per fiber, is the same impulse per fiber summed
/// in f64 by the stage that made it (the immersed-boundary forcing), and gives the force instead
/// of the sum of the single-precision particle impulses.
pub fn fiber_loads(
    fibers: &FiberSet,
    impulse: &[[f32; 3]],
    exact: &[[f64; 3]],
    dt: f32,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    if impulse.len() != fibers.pos.len() {
        return (Vec::new(), Vec::new());
    }
    let dt = dt as f64;
    (0..fibers.fiber_count())
        .map(|f| {
            let r = fibers.fiber_range(f);
            let mut c = [0.0f64; 3];
            for x in &fibers.pos[r.clone()] {
                for a in 0..3 {
                    c[a] += x[a] as f64 / r.len() as f64;
                }
            }
            let (mut force, mut torque) = ([0.0f64; 3], [0.0f64; 3]);
            for (x, j) in fibers.pos[r.clone()].iter().zip(&impulse[r]) {
                let arm: [f64; 3] = std::array::from_fn(|a| x[a] as f64 - c[a]);
                let j: [f64; 3] = std::array::from_fn(|a| j[a] as f64 / dt);
                let t = cross(arm, j);
                for a in 0..3 {
                    force[a] += j[a];
                    torque[a] += t[a];
                }
            }
            match exact.get(f).filter(|_| exact.len() == fibers.fiber_count()) {
                Some(j) => (j.map(|j| j / dt), torque),
                None => (force, torque),
            }
        })
        .unzip()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A cylinder of diameter `diameter` (m) and span `span` (m) along `axis` in a uniform stream of
/// speed `speed` (m/s) along `stream` in a fluid of density `density` (kg/m³): the reference for
/// its drag and lift coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BluffBody {
    /// Direction of the undisturbed stream (any length, not zero).
    pub stream: [f64; 3],
    /// Direction of the cylinder's axis (any length, not along the stream).
    pub axis: [f64; 3],
    /// Stream speed U (m/s).
    pub speed: f64,
    /// Diameter D (m).
    pub diameter: f64,
    /// Span s (m): the length of cylinder that carries the force.
    pub span: f64,
    /// Fluid density ρ (kg/m³).
    pub density: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = dot(v, v).sqrt();
    v.map(|x| x / n)
}

impl BluffBody {
    /// The body of these fields, checked by [`BluffBody::validate`].
    pub fn new(
        stream: [f64; 3],
        axis: [f64; 3],
        speed: f64,
        diameter: f64,
        span: f64,
        density: f64,
    ) -> Result<Self, crate::ParamError> {
        let body = Self {
            stream,
            axis,
            speed,
            diameter,
            span,
            density,
        };
        body.validate().map(|()| body)
    }

    /// `[C_D, C_L]` of the force `force` (N): its components along the stream and along
    /// `axis × stream`, over `½ρU²·D·s`.
    pub fn coefficients(&self, force: [f64; 3]) -> [f64; 2] {
        let e_u = unit(self.stream);
        let e_l = unit(cross(self.axis, e_u));
        let q = 0.5 * self.density * self.speed * self.speed * self.diameter * self.span;
        [dot(force, e_u) / q, dot(force, e_l) / q]
    }

    /// `[C_D, C_L]` of fiber `fiber` under the force of the last step
    /// ([`crate::Diagnostics::fiber_force`]); `None` when there is no such fiber or no step yet.
    pub fn fiber_coefficients(&self, diagnostics: &crate::Diagnostics, fiber: usize) -> Option<[f64; 2]> {
        diagnostics.fiber_force.get(fiber).map(|f| self.coefficients(*f))
    }

    /// Speed, diameter, span and density finite and > 0; the stream and the axis finite, not
    /// zero and not parallel (the lift direction `axis × stream` must exist).
    pub fn validate(&self) -> crate::validate::Checked {
        use crate::validate::ParamError;
        for (name, x) in [
            ("speed", self.speed),
            ("diameter", self.diameter),
            ("span", self.span),
            ("density", self.density),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(ParamError::new(name, format!("must be > 0 (got {x})")));
            }
        }
        for (name, v) in [("stream", self.stream), ("axis", self.axis)] {
            if !(v.iter().all(|x| x.is_finite()) && dot(v, v) > 0.0) {
                return Err(ParamError::new(name, format!("must be a non-zero vector (got {v:?})")));
            }
        }
        let across = cross(unit(self.axis), unit(self.stream));
        if dot(across, across) < 1e-12 {
            return Err(ParamError::new("axis", "must not be along the stream"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fibers::FiberMaterial;

    /// Two opposite impulses on a straight fiber make a pure couple: no net force, torque
    /// `arm × J / dt`; a uniform impulse makes a pure force about the centroid.
    #[test]
    fn a_couple_has_no_force_and_the_torque_of_its_arm() {
        let mut fibers = FiberSet::new();
        let pts = [[0.0f32, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]];
        fibers.add_fiber(&pts, FiberMaterial::default()).unwrap();
        fibers.add_fiber(&pts, FiberMaterial::default()).unwrap();
        let j = [
            [0.0, -1.0, 0.0],
            [0.0; 3],
            [0.0, 1.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 2.0, 0.0],
        ];
        let (force, torque) = fiber_loads(&fibers, &j, &[], 0.5);
        assert_eq!(force, [[0.0; 3], [0.0, 12.0, 0.0]]);
        // Arms ∓0.5 m along x, forces ∓2 N along y: 2 × 0.5 × 2 N·m about +z.
        assert_eq!(torque, [[0.0, 0.0, 2.0], [0.0; 3]]);
        assert_eq!(fiber_loads(&fibers, &j[..2], &[], 0.5), (Vec::new(), Vec::new()));
        // Per-fiber sums made elsewhere in f64 give the force; the torque stays the particles'.
        let exact = [[1e-9, 0.0, 0.0], [0.0, 6.0, 0.0]];
        let (force, again) = fiber_loads(&fibers, &j, &exact, 0.5);
        assert_eq!((force, again), (vec![[2e-9, 0.0, 0.0], [0.0, 12.0, 0.0]], torque));
    }

    /// `C_D = 2F_U/(ρU²Ds)` along the stream, `C_L` along axis × stream, whatever the scale of
    /// the direction vectors.
    #[test]
    fn coefficients_are_the_force_over_the_dynamic_pressure_on_the_frontal_area() {
        let body = BluffBody::new([2.0, 0.0, 0.0], [0.0, 0.0, 3.0], 2.0, 0.5, 0.1, 1000.0).unwrap();
        // ½ρU²Ds = 0.5·1000·4·0.5·0.1 = 100 N.
        let [cd, cl] = body.coefficients([136.0, -33.0, 7.0]);
        assert!((cd - 1.36).abs() < 1e-12 && (cl + 0.33).abs() < 1e-12, "{cd} {cl}");
        // A stream along y past the same cylinder: the lift is along −x.
        let across = BluffBody {
            stream: [0.0, 1.0, 0.0],
            ..body
        };
        let [cd, cl] = across.coefficients([136.0, -33.0, 7.0]);
        assert!((cd + 0.33).abs() < 1e-12 && (cl + 1.36).abs() < 1e-12, "{cd} {cl}");
    }

    /// A body's reference needs a positive speed, size and density and a lift direction: an axis
    /// along the stream has none.
    #[test]
    fn a_body_is_valid_only_across_a_stream_with_positive_scales() {
        let body = BluffBody::new([2.0, 0.0, 0.0], [0.0, 0.0, 3.0], 2.0, 0.5, 0.1, 1000.0).unwrap();
        let along = BluffBody {
            axis: [-1.0, 0.0, 0.0],
            ..body
        };
        assert_eq!(along.validate().unwrap_err().path, "axis");
        let still = BluffBody::new(body.stream, body.axis, 0.0, 0.5, 0.1, 1000.0);
        assert_eq!(still.unwrap_err().path, "speed");
    }
}
