//! Advection of the face velocities by themselves, `∂u/∂t + (u·∇)u = 0`.
//!
//! Schemes ([`AdvectionScheme`]):
//! - [`semi_lagrangian`]: Stam's unconditionally stable method with an RK2 (midpoint) backtrace and
//!   trilinear interpolation — first order, diffusive;
//! - [`cubic`]: the same backtrace with clamped Catmull–Rom sampling of the field (Fedkiw et al.
//!   2001), far less numerical diffusion per step — second order with Crank–Nicolson viscosity,
//!   the default;
//! - [`maccormack`]: MacCormack (Selle et al. 2008) and BFECC (Kim et al. 2005) error-corrected
//!   semi-Lagrangian steps, second order, clamped against new extrema;
//! - [`muscl`]: flux-form finite volumes (MUSCL with a limiter, Kurganov–Tadmor flux), the
//!   momentum-conserving option: total momentum changes only by round-off in a periodic box;
//!   substepped to its CFL limit;
//! - [`foster_metaxas`]: the explicit finite-difference advection of Foster & Metaxas (1996), the
//!   original system's, stable only for `dt·max(|u|+|v|+|w|)/dx ≤ 1` — larger steps are refused.

pub mod cubic;
pub mod foster_metaxas;
pub mod maccormack;
pub mod muscl;
pub mod semi_lagrangian;

use super::crank_nicolson::ViscousTimeScheme;
use crate::error::SimResult;
use crate::grid::interp::Interp;
use crate::grid::{FaceMasks, GridDims, MacVelocity};
use serde::{Deserialize, Serialize};

/// Advection scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum AdvectionScheme {
    /// Semi-Lagrangian, RK2 backtrace, trilinear interpolation (Stam 1999).
    SemiLagrangian,
    /// Semi-Lagrangian, RK2 backtrace, clamped Catmull–Rom interpolation (Fedkiw et al. 2001).
    #[default]
    SemiLagrangianCubic,
    /// MacCormack with extremum clamping (Selle et al. 2008).
    MacCormack,
    /// Back-and-forth error compensation and correction with clamping (Kim et al. 2005).
    Bfecc,
    /// Explicit upwind finite differences (Foster & Metaxas 1996); CFL-limited.
    FosterMetaxas,
    /// Flux-form finite volumes, MUSCL-limited Kurganov–Tadmor flux, SSP-RK3 substepped to a
    /// Courant number of 0.5: conserves momentum ([`muscl`]).
    Conservative,
    /// Advection switched off (Stokes flow).
    None,
}

impl AdvectionScheme {
    /// The scene-format name of the scheme.
    pub fn name(self) -> &'static str {
        match self {
            Self::SemiLagrangian => "semi_lagrangian",
            Self::SemiLagrangianCubic => "semi_lagrangian_cubic",
            Self::MacCormack => "maccormack",
            Self::Bfecc => "bfecc",
            Self::FosterMetaxas => "foster_metaxas",
            Self::Conservative => "conservative",
            Self::None => "none",
        }
    }

    /// The order at which the fluid step with this advection and `viscous_time` converges when
    /// the grid is refined at a fixed CFL number, as measured on the decaying Beltrami flow
    /// (`tests/beltrami_flow.rs`): backward-Euler viscosity and the trilinear and upwind
    /// schemes cap it at one.
    pub fn expected_order(self, viscous_time: ViscousTimeScheme) -> u32 {
        let viscous = match viscous_time {
            ViscousTimeScheme::CrankNicolson => 2,
            ViscousTimeScheme::BackwardEuler => 1,
        };
        match self {
            Self::SemiLagrangian | Self::FosterMetaxas => 1,
            Self::SemiLagrangianCubic | Self::MacCormack | Self::Bfecc | Self::Conservative | Self::None => viscous,
        }
    }
}

/// One line on the fluid's schemes for `fiberflow info`: names and expected order.
pub fn describe(params: &crate::fluid::FluidParams) -> String {
    let (scheme, viscous_time) = (params.advection, params.viscous_time);
    let visc = match viscous_time {
        ViscousTimeScheme::CrankNicolson => "crank_nicolson",
        ViscousTimeScheme::BackwardEuler => "backward_euler",
    };
    format!(
        "advection {}, viscosity {visc}: order {} at a fixed CFL number",
        scheme.name(),
        scheme.expected_order(viscous_time)
    )
}

/// Scratch face fields; the viscosity solve borrows them after advection.
#[derive(Debug)]
pub struct AdvectWorkspace {
    /// Copy of the velocity before advection (the advecting field).
    pub src: MacVelocity,
    /// Scratch field (intermediate results of the multi-pass schemes).
    pub tmp1: MacVelocity,
    /// Second scratch field.
    pub tmp2: MacVelocity,
}

impl AdvectWorkspace {
    /// Zeroed fields of `dims`.
    pub fn new(dims: GridDims) -> Self {
        Self {
            src: MacVelocity::zeros(dims),
            tmp1: MacVelocity::zeros(dims),
            tmp2: MacVelocity::zeros(dims),
        }
    }
    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        12 * self.src.c.iter().map(Vec::len).sum::<usize>()
    }
}

/// A kernel run on each face row of the advected field just after it is written (while it is in
/// the cache): `(axis, row, values)`, row `row` along x of component `axis`. The splitting
/// predictor ([`crate::fluid::splitting`]) applies the forcing after the advection this way.
pub type RowHook<'a> = dyn Fn(usize, usize, &mut [f32]) + Sync + 'a;

/// Where the field to advect is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// In `vel` (copied into the workspace first).
    Vel,
    /// Already in the workspace's `src` (written there by the stage before, e.g. the first half
    /// of the forcing); `vel` then only provides the fixed faces, which both share.
    Workspace,
}

/// Advect over `dt` seconds with `scheme` into `vel`, then run `post` (if any) on every row of the
/// result: fused into the semi-Lagrangian passes, one more pass for the other schemes.
///
/// The characteristics are always traced through the velocity in `vel` on entry (the projected
/// velocity uⁿ); the advected field is `vel` itself or, with [`Source::Workspace`], the field the
/// stage before left in `ws.src` (uⁿ plus the first half of the forcing). Tracing through that
/// forced field instead would put the trajectories off by O(dt·|∇p|/ρ) and make every scheme
/// first order in time. The result is written into a scratch field and swapped into `vel`.
#[allow(clippy::too_many_arguments)]
pub fn advect(
    vel: &mut MacVelocity,
    masks: &FaceMasks,
    periodic: [bool; 3],
    scheme: AdvectionScheme,
    dt: f32,
    ws: &mut AdvectWorkspace,
    source: Source,
    post: Option<&RowHook<'_>>,
) -> SimResult<()> {
    let AdvectWorkspace { src, tmp1, tmp2 } = ws;
    let phi: &MacVelocity = if source == Source::Workspace { src } else { vel };
    match scheme {
        AdvectionScheme::SemiLagrangian => {
            semi_lagrangian::advect_field_then(vel, phi, tmp1, masks, periodic, dt, Interp::Trilinear, post);
            std::mem::swap(vel, tmp1);
            return Ok(());
        }
        AdvectionScheme::SemiLagrangianCubic => {
            semi_lagrangian::advect_field_then(vel, phi, tmp1, masks, periodic, dt, Interp::CatmullRom, post);
            std::mem::swap(vel, tmp1);
            return Ok(());
        }
        AdvectionScheme::MacCormack => {
            maccormack::maccormack(vel, phi, masks, periodic, dt, tmp1, tmp2);
            std::mem::swap(vel, tmp2);
        }
        AdvectionScheme::Bfecc => {
            maccormack::bfecc(vel, phi, masks, periodic, dt, tmp1, tmp2);
            std::mem::swap(vel, tmp2);
        }
        AdvectionScheme::Conservative => {
            // The field to advect in `src`, which the scheme consumes as a stage field.
            if source == Source::Vel {
                copy_into(src, vel);
            }
            muscl::advect(vel, src, tmp2, tmp1, masks, periodic, dt);
            std::mem::swap(vel, tmp2);
        }
        AdvectionScheme::FosterMetaxas => {
            if source == Source::Vel {
                copy_into(src, vel);
            }
            foster_metaxas::advect(src, vel, masks, periodic, dt)?;
        }
        AdvectionScheme::None => {
            if source == Source::Workspace {
                copy_into(vel, src);
            }
        }
    }
    if let Some(post) = post {
        for_each_row(vel, post);
    }
    Ok(())
}

/// Run `hook` on every face row of `vel`.
pub(crate) fn for_each_row(vel: &mut MacVelocity, hook: &RowHook<'_>) {
    use rayon::prelude::*;
    let dims = vel.dims;
    for (a, c) in vel.c.iter_mut().enumerate() {
        c.par_chunks_mut(dims.face_shape(a)[0])
            .enumerate()
            .for_each(|(row, o)| hook(a, row, o));
    }
}

pub(crate) fn copy_into(dst: &mut MacVelocity, src: &MacVelocity) {
    use rayon::prelude::*;
    for a in 0..3 {
        dst.c[a]
            .par_iter_mut()
            .zip(src.c[a].par_iter())
            .for_each(|(d, s)| *d = *s);
    }
}
