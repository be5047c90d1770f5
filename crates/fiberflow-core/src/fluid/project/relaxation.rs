//! Red–black successive over-relaxation on the pressure Poisson system — the iterative method of
//! the original system (Foster & Metaxas 1996 relax the pressure cell by cell). Red–black ordering
//! makes a sweep parallel and its result independent of the thread count. One iteration is a red
//! and a black half sweep; the true residual is checked after each, so the count is exact.
//! Convergence needs O(n) iterations on an n³ grid even with a good ω (O(n²) for Gauss–Seidel):
//! this is the baseline the multigrid solver is measured against.

use super::poisson::{Level, NullSpace};
use super::SolveStats;

/// Iterate from the warm start `x` until `‖b − A x‖ ≤ tol·‖b‖` or `max_iterations` sweeps.
/// `scratch` holds the residual.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    level: &Level,
    null: &NullSpace,
    x: &mut [f32],
    b: &[f32],
    scratch: &mut [f32],
    bnorm: f64,
    tol: f64,
    max_iterations: usize,
    omega: f32,
) -> SolveStats {
    let target = tol * bnorm;
    let mut rr = level.residual(x, b, scratch);
    let mut iterations = 0;
    while rr.sqrt() > target && iterations < max_iterations {
        level.sweep_pair(x, b, true, omega);
        iterations += 1;
        if null.is_singular() && iterations % 64 == 0 {
            // Keep the free constant from drifting (it would cost f32 precision).
            null.remove_mean(level, x);
        }
        rr = level.residual(x, b, scratch);
        if !rr.is_finite() {
            break;
        }
    }
    SolveStats {
        iterations,
        residual: rr.sqrt() / bnorm,
        converged: rr.sqrt() <= target,
    }
}
