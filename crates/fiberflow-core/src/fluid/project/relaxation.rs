//! Red–black successive over-relaxation on the pressure Poisson system — the iterative method of
//! the original system (Foster & Metaxas 1996 relax the pressure cell by cell). Red–black ordering
//! makes a sweep parallel and its result independent of the thread count. One iteration is a red
//! and a black half sweep; the true residual is checked after each, so the count is exact.
//! Convergence needs O(n) iterations on an n³ grid even with a good ω (O(n²) for Gauss–Seidel):
//! this is the baseline the multigrid solver is measured against.

use super::poisson::{Level, NullSpace};
use super::SolveStats;
use rayon::prelude::*;

/// Iterate from the warm start `x` until `‖b − A x‖ ≤ tol·‖b‖` or `max_iterations` sweeps; on
/// entry `r` holds the warm start's residual and `rr0` its squared norm.
///
/// Defect-correction form, so that f32 sweeps reach tolerances near f32 round-off: with the
/// residual `r = b − A x` (from the f64 iterate), sweep `A e = r` from `e = 0` until its residual
/// `r − A e` has fallen 1000-fold (or to the target), then `x += e` and recompute `r`. Each sweep
/// is one iteration; the stopping test uses the residual of the current `x + e`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    level: &Level,
    null: &NullSpace,
    x: &mut [f64],
    r: &mut [f32],
    e: &mut [f32],
    scratch: &mut [f32],
    true_residual: impl Fn(&[f64], &mut [f32]) -> f64,
    rr0: f64,
    bnorm: f64,
    tol: f64,
    max_iterations: usize,
    omega: f32,
) -> SolveStats {
    let target = tol * bnorm;
    let mut rr = rr0;
    let mut iterations = 0;
    while rr.sqrt() > target && iterations < max_iterations {
        let inner_target = target.max(1e-3 * rr.sqrt());
        let mut first = true;
        loop {
            if first {
                level.sweep(e, r, 0, omega, true);
                level.sweep(e, r, 1, omega, false);
                first = false;
            } else {
                level.sweep_pair(e, r, true, omega);
            }
            iterations += 1;
            let ri = level.residual(e, r, scratch);
            if ri.sqrt() <= inner_target || iterations >= max_iterations || !ri.is_finite() {
                break;
            }
        }
        null.remove_mean(level, e);
        x.par_iter_mut().zip(e.par_iter()).for_each(|(x, &e)| *x += e as f64);
        let previous = rr;
        rr = true_residual(x, r);
        if !rr.is_finite() || rr > 0.25 * previous {
            // A whole correction no longer halves the residual: the f32 sweeps have hit round-off.
            break;
        }
    }
    SolveStats {
        iterations,
        residual: rr.sqrt() / bnorm,
        converged: rr.sqrt() <= target,
        target: tol,
    }
}
