//! Elastic forces of one fiber and their derivatives (see the module doc of [`super`] for the
//! energies): Hookean stretch springs with damping along the spring, and the finite-difference
//! beam bending energy `Σ (EI/2ℓ_i³)|x_{i−1} − 2x_i + x_{i+1}|²`.

use super::{dot, norm, sub, FiberMaterial};

/// Bending coefficient `EI/ℓ_i³` (N/m) of interior particle `i` (local index, `0 < i < n−1`).
#[inline]
pub fn bending_coefficient(mat: &FiberMaterial, rest: &[f32], i: usize) -> f32 {
    let l = 0.5 * (rest[i - 1] + rest[i]);
    mat.bending_stiffness / (l * l * l)
}

/// Add stretch and bending forces (N) of one fiber (local slices) onto `force`. Damping is left
/// to the integrator.
pub fn add_elastic_forces(pos: &[[f32; 3]], rest: &[f32], mat: &FiberMaterial, force: &mut [[f32; 3]]) {
    let n = pos.len();
    for s in 0..n.saturating_sub(1) {
        let d = sub(pos[s + 1], pos[s]);
        let l = norm(d);
        if l <= 0.0 {
            continue;
        }
        let k = mat.spring_constant(rest[s]);
        let mag = k * (l - rest[s]) / l;
        for a in 0..3 {
            force[s][a] += mag * d[a];
            force[s + 1][a] -= mag * d[a];
        }
    }
    if mat.bending_stiffness > 0.0 {
        for i in 1..n.saturating_sub(1) {
            let kb = bending_coefficient(mat, rest, i);
            for a in 0..3 {
                let b = pos[i - 1][a] - 2.0 * pos[i][a] + pos[i + 1][a];
                force[i - 1][a] -= kb * b;
                force[i][a] += 2.0 * kb * b;
                force[i + 1][a] -= kb * b;
            }
        }
    }
}

/// Add the spring damping force `γ((v_j − v_i)·d̂)d̂` (N) of one fiber onto `force`.
pub fn add_damping_forces(pos: &[[f32; 3]], vel: &[[f32; 3]], mat: &FiberMaterial, force: &mut [[f32; 3]]) {
    let g = mat.stretch_damping;
    if g == 0.0 {
        return;
    }
    for s in 0..pos.len().saturating_sub(1) {
        let d = sub(pos[s + 1], pos[s]);
        let l = norm(d);
        if l <= 0.0 {
            continue;
        }
        let dv = sub(vel[s + 1], vel[s]);
        let mag = g * dot(dv, d) / (l * l);
        for a in 0..3 {
            force[s][a] += mag * d[a];
            force[s + 1][a] -= mag * d[a];
        }
    }
}

/// Elastic energy (J) of one fiber: stretch + bending.
pub fn elastic_energy(pos: &[[f32; 3]], rest: &[f32], mat: &FiberMaterial) -> f64 {
    let n = pos.len();
    let mut e = 0.0f64;
    for s in 0..n.saturating_sub(1) {
        let dl = (norm(sub(pos[s + 1], pos[s])) - rest[s]) as f64;
        e += 0.5 * mat.spring_constant(rest[s]) as f64 * dl * dl;
    }
    for i in 1..n.saturating_sub(1) {
        let kb = bending_coefficient(mat, rest, i) as f64;
        let mut b2 = 0.0f64;
        for a in 0..3 {
            let b = (pos[i - 1][a] - 2.0 * pos[i][a] + pos[i + 1][a]) as f64;
            b2 += b * b;
        }
        e += 0.5 * kb * b2;
    }
    e
}
