//! Implicit (backward-Euler) viscosity: solve `(I − ν·dt·∇²)uⁿ⁺¹ = u*` for each component.
//! (Implementation in progress.)
use crate::error::SimResult;
use crate::grid::{DomainBoundaries, FaceMasks, MacVelocity};
use serde::{Deserialize, Serialize};

/// Parameters of the implicit viscosity solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViscosityParams {
    /// Relative residual tolerance of the Jacobi-preconditioned CG. Default 1e-6.
    pub tolerance: f64,
    /// Iteration cap. Default 200.
    pub max_iterations: usize,
}
impl Default for ViscosityParams {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            max_iterations: 200,
        }
    }
}

#[derive(Debug, Default)]
pub struct ViscosityWorkspace {}
impl ViscosityWorkspace {
    pub fn bytes(&self) -> usize {
        0
    }
}

#[allow(clippy::too_many_arguments)]
pub fn diffuse(
    _vel: &mut MacVelocity,
    _masks: &FaceMasks,
    _bc: &DomainBoundaries,
    _nu: f32,
    _dt: f32,
    _params: &ViscosityParams,
    _scratch: &mut crate::fluid::advect::AdvectWorkspace,
    _ws: &mut ViscosityWorkspace,
) -> SimResult<usize> {
    Ok(0)
}
