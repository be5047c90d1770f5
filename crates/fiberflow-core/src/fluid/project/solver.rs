//! The linear solvers of the pressure Poisson system behind one trait: a solver takes the
//! problem (the fine level, its null space, the true residual of an f64 iterate, the start's
//! residual and the target) and the iterate, and reports what it did.

use super::mgpcg::Hierarchy;
use super::pcg::{self, CgVectors};
use super::poisson::{jacobi, Level, NullSpace};
use super::{relaxation, SolveStats};

/// One solve of `A x = b` on the fine level, from a warm start whose residual is already in the
/// solver's `r`.
pub(super) struct PoissonProblem<'a, R> {
    pub level: &'a Level,
    pub null: &'a NullSpace,
    /// `true_residual(x, r)` writes `r = b − A x` (in f64 from `x`) and returns `‖r‖²`.
    pub true_residual: R,
    /// `‖r‖²` of the warm start.
    pub rr0: f64,
    /// `‖b‖ > 0`.
    pub bnorm: f64,
    /// Relative tolerance: stop at `‖b − A x‖ ≤ tol·‖b‖`.
    pub tol: f64,
    /// Iteration cap (≥ 1).
    pub max_iterations: usize,
}

/// A solver of the pressure Poisson system.
pub(super) trait PoissonSolver {
    /// Iterate `x` towards the solution of `problem`, with `v` as its vectors (`v.r` holds the
    /// warm start's residual).
    fn solve<R: Fn(&[f64], &mut [f32]) -> f64>(
        &mut self,
        problem: &PoissonProblem<'_, R>,
        x: &mut [f64],
        v: CgVectors<'_>,
    ) -> SolveStats;
}

/// Conjugate gradient preconditioned by one multigrid V-cycle (McAdams et al. 2010).
pub(super) struct Mgpcg<'a>(pub &'a mut Hierarchy);

/// Conjugate gradient preconditioned by the diagonal (Jacobi).
pub(super) struct JacobiPcg;

/// Red–black SOR with over-relaxation factor ω in (0, 2), capped at 20 sweeps per CG iteration
/// of the cap.
pub(super) struct Sor(pub f32);

impl PoissonSolver for Mgpcg<'_> {
    fn solve<R: Fn(&[f64], &mut [f32]) -> f64>(
        &mut self,
        p: &PoissonProblem<'_, R>,
        x: &mut [f64],
        v: CgVectors<'_>,
    ) -> SolveStats {
        let (mg, fine) = (&mut *self.0, p.level);
        pcg::solve(p, x, v, |r, z, q| mg.precondition(fine, r, z, q))
    }
}

impl PoissonSolver for JacobiPcg {
    fn solve<R: Fn(&[f64], &mut [f32]) -> f64>(
        &mut self,
        p: &PoissonProblem<'_, R>,
        x: &mut [f64],
        v: CgVectors<'_>,
    ) -> SolveStats {
        let fine = p.level;
        pcg::solve(p, x, v, |r, z, _| jacobi(fine, r, z))
    }
}

impl PoissonSolver for Sor {
    fn solve<R: Fn(&[f64], &mut [f32]) -> f64>(
        &mut self,
        p: &PoissonProblem<'_, R>,
        x: &mut [f64],
        v: CgVectors<'_>,
    ) -> SolveStats {
        let CgVectors { r, d, q, .. } = v;
        relaxation::solve(
            p.level,
            p.null,
            x,
            r,
            d,
            q,
            &p.true_residual,
            p.rr0,
            p.bnorm,
            p.tol,
            p.max_iterations * 20,
            self.0,
        )
    }
}
