//! Boundary conditions on the face velocities.
//!
//! Applied after advection and viscosity and before the projection: every *fixed* face (see
//! [`crate::grid::FaceMasks`]) gets its prescribed normal velocity — the inflow profile on inflow
//! faces, zero on walls and on faces touching obstacles. Outflow faces take the velocity of the
//! adjacent interior face (zero normal gradient); the projection then corrects them. Periodic axes
//! copy face 0 onto the duplicate face `n`. Tangential wall conditions (no-slip, moving lid,
//! free-slip) act through ghost values in the viscosity stencil ([`super::viscosity`]).

use crate::grid::{Boundary, DomainBoundaries, Face, FaceMasks, GridDims, MacVelocity};

/// Enforce the boundary conditions on `vel` in place.
pub fn enforce(vel: &mut MacVelocity, masks: &FaceMasks, bc: &DomainBoundaries) {
    let dims = vel.dims;
    let extent = dims.extent();
    for axis in 0..3 {
        let s = dims.face_shape(axis);
        let field = &mut vel.c[axis];
        let fixed = &masks.fixed[axis];
        // Interior and boundary fixed faces (only those: a few percent of the faces).
        for &idx in &masks.fixed_list[axis] {
            let q = idx as usize;
            let (i, j, k) = (q % s[0], (q / s[0]) % s[1], q / (s[0] * s[1]));
            let f = [i, j, k][axis];
            field[q] = if f == 0 || f == dims.n[axis] {
                let face = Face::ALL[2 * axis + usize::from(f == dims.n[axis])];
                if bc.get(face).fixes_normal() {
                    bc.wall_velocity(face, axis, dims.face_pos(axis, i, j, k), extent)
                } else {
                    0.0
                }
            } else {
                0.0
            };
        }
        // Outflow faces: zero normal gradient. Periodic: copy face 0 onto face n.
        for side in 0..2 {
            let face = Face::ALL[2 * axis + side];
            match bc.get(face) {
                Boundary::Outflow => copy_layer(field, fixed, &dims, axis, side),
                Boundary::Periodic if side == 1 => sync_periodic_layer(field, &dims, axis),
                _ => {}
            }
        }
    }
}

fn layer_indices(dims: &GridDims, axis: usize, layer: usize) -> impl Iterator<Item = usize> + '_ {
    let s = dims.face_shape(axis);
    let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
    (0..s[a2]).flat_map(move |q| {
        (0..s[a1]).map(move |p| {
            let mut idx = [0usize; 3];
            idx[axis] = layer;
            idx[a1] = p;
            idx[a2] = q;
            dims.face(axis, idx[0], idx[1], idx[2])
        })
    })
}

fn copy_layer(field: &mut [f32], fixed: &[u8], dims: &GridDims, axis: usize, side: usize) {
    let n = dims.n[axis];
    let (dst, src) = if side == 0 {
        (0, 1.min(n))
    } else {
        (n, n.saturating_sub(1))
    };
    for (d, s) in layer_indices(dims, axis, dst).zip(layer_indices(dims, axis, src)) {
        if fixed[d] == 0 {
            field[d] = field[s];
        }
    }
}

/// Copy face layer 0 of component `axis` onto the duplicate layer `n` (periodic axis).
pub fn sync_periodic_layer(field: &mut [f32], dims: &GridDims, axis: usize) {
    let n = dims.n[axis];
    for (d, s) in layer_indices(dims, axis, n).zip(layer_indices(dims, axis, 0)) {
        field[d] = field[s];
    }
}

/// Make every periodic duplicate face equal to its partner.
pub fn sync_periodic(vel: &mut MacVelocity, bc: &DomainBoundaries) {
    let dims = vel.dims;
    for axis in 0..3 {
        if bc.periodic(axis) {
            sync_periodic_layer(&mut vel.c[axis], &dims, axis);
        }
    }
}
