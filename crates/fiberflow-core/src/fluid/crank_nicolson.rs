//! Time integration of the viscous term: Crank–Nicolson (default) or backward Euler.
//!
//! Backward Euler, `(I − ν dt ∇²) uⁿ⁺¹ = u*`, is L-stable but first order in time: its error
//! ≈ ½(ν dt k²)² per step in a mode of wavenumber k, which at a fixed CFL number caps any flow
//! whose decay matters at first order. Crank–Nicolson is second order:
//! `(I − ½ν dt ∇²) uⁿ⁺¹ = (I + ½ν dt ∇²) a + F`, where `a` is the advected field and `F` the
//! step's forcing increment (body forces, coupling force density, pressure impulse), which the
//! advection stage leaves in its scratch (`u* = a + F`; [`needs_forcing`]). The forcing stays out of the
//! explicit half: diffusing it explicitly turns the no-slip ghost rule into an O(ν dt/dx²) error
//! next to walls (a forced channel off by 2%, the lid-driven cavity unstable). It is computed with
//! the backward-Euler solver over half the step: if `v = (I − ½ν dt ∇²)⁻¹ (a + F/2)` then
//! `2v − a = (I − ½ν dt ∇²)⁻¹ ((I + ½ν dt ∇²) a + F)` exactly, the walls' Dirichlet data entering
//! once through each half, so the solver, its boundary data and its stopping rule are shared.
//! Fixed faces keep `u*` (`F = 0` there). Its amplification of the shortest grid modes tends to −1
//! as ν dt/dx² grows, where backward Euler damps them; that is the reason to choose backward Euler.

use super::viscosity::{self, ViscosityParams, ViscosityWorkspace};
use crate::error::SimResult;
use crate::grid::{DomainBoundaries, FaceMasks, MacVelocity};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the viscous term is integrated in time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ViscousTimeScheme {
    /// `(I − ν dt ∇²) uⁿ⁺¹ = u*`: first order, L-stable.
    BackwardEuler,
    /// `(I − ½ν dt ∇²) uⁿ⁺¹ = (I + ½ν dt ∇²) a + F`: second order (the module's doc).
    #[default]
    CrankNicolson,
}

/// Whether the advection stage must leave the step's forcing increment for [`diffuse_in_time`]
/// (in the advection workspace's `tmp1`).
pub fn needs_forcing(scheme: ViscousTimeScheme, nu: f32) -> bool {
    scheme == ViscousTimeScheme::CrankNicolson && nu != 0.0
}

/// Diffuse `vel` (the advected and forced `u*`) over `dt` with `scheme`. For Crank–Nicolson,
/// `scratch[0]` holds on entry the step's forcing increment `F` per face, as the advection stage
/// left it ([`needs_forcing`]), and `keep` (the force-density accumulator, zero between the
/// advection and the next coupling) holds the advected field during the solve and is zero again
/// on return. Returns the solver's iterations, summed over components.
#[allow(clippy::too_many_arguments)]
pub fn diffuse_in_time(
    scheme: ViscousTimeScheme,
    vel: &mut MacVelocity,
    masks: &FaceMasks,
    bc: &DomainBoundaries,
    nu: f32,
    dt: f32,
    params: &ViscosityParams,
    scratch: [&mut MacVelocity; 3],
    ws: &mut ViscosityWorkspace,
    keep: &mut MacVelocity,
) -> SimResult<usize> {
    if !needs_forcing(scheme, nu) {
        return viscosity::diffuse(vel, masks, bc, nu, dt, params, scratch, ws);
    }
    // keep ← a = u* − F (what the explicit half acts on); vel ← a + F/2 (the half-step input).
    for c in 0..3 {
        vel.c[c]
            .par_iter_mut()
            .zip(keep.c[c].par_iter_mut())
            .zip(scratch[0].c[c].par_iter())
            .for_each(|((v, k), f)| {
                *k = *v - *f;
                *v -= 0.5 * *f;
            });
    }
    let its = viscosity::diffuse(vel, masks, bc, nu, 0.5 * dt, params, scratch, ws)?;
    for c in 0..3 {
        vel.c[c]
            .par_iter_mut()
            .zip(keep.c[c].par_iter_mut())
            .for_each(|(v, a)| {
                *v = 2.0 * *v - *a;
                *a = 0.0;
            });
    }
    Ok(its)
}
