//! The pressure Poisson system as a [`CgSystem`] of the fluid's one PCG ([`crate::fluid::linalg`]),
//! with the preconditioner a parameter: Jacobi (`1/diag`, the `Pcg` solver) or one multigrid
//! V-cycle ([`super::mgpcg`]).
//!
//! Vectors are f32, the iterate is f64 and every inner product is accumulated in f64 over fixed
//! chunks. The solve is verified: the reported residual is always the true one, except for a
//! loose target (≥ [`TRUST_RECURSIVE`], such as the round-off floor a time step applies), met on
//! the recursive residual alone (one pass less; `tests/projection.rs` checks the reported value
//! against `‖∇·u‖` of the projected velocity). On a closed domain the right-hand side has been
//! projected onto the range of `A`; the preconditioned residual is projected too, so the iterates
//! never accumulate a null-space component. `x += α d` waits for the next pass that reads `d`.

use super::poisson::{dot, r_update, x_update, x_update_xpby, Level, NullSpace};
use super::solver::PoissonProblem;
use super::SolveStats;
#[cfg(doc)]
use crate::fluid::linalg::TRUST_RECURSIVE;
use crate::fluid::linalg::{self, CgControl, CgSystem};

/// The vectors PCG needs, all of the fine level's length.
pub(crate) struct CgVectors<'a> {
    pub r: &'a mut [f32],
    pub d: &'a mut [f32],
    pub q: &'a mut [f32],
    pub z: &'a mut [f32],
}

/// The pressure system: the fine level, its null space, the f64 iterate, the vectors, the true
/// residual and the preconditioner, and the step length of an `x += α d` not applied yet.
struct PressureCg<'a, T, P> {
    level: &'a Level,
    null: &'a NullSpace,
    x: &'a mut [f64],
    v: CgVectors<'a>,
    true_residual: T,
    precond: P,
    pending: f64,
}

impl<T, P> CgSystem for PressureCg<'_, T, P>
where
    T: Fn(&[f64], &mut [f32]) -> f64,
    P: FnMut(&[f32], &mut [f32], &mut [f32]) -> f64,
{
    fn restart(&mut self) -> f64 {
        let rz = self.precondition();
        self.v.d.copy_from_slice(self.v.z);
        rz
    }

    fn apply_dot(&mut self) -> f64 {
        self.level.apply_dot(self.v.d, self.v.q)
    }

    fn step(&mut self, alpha: f64) -> f64 {
        self.pending = alpha;
        r_update(self.v.r, self.v.q, alpha)
    }

    /// `z = M⁻¹ r`, projected off the null space on a singular system (`z·r` then recomputed).
    fn precondition(&mut self) -> f64 {
        let CgVectors { r, z, q, .. } = &mut self.v;
        let rz = (self.precond)(r, z, q);
        if !self.null.is_singular() {
            return rz;
        }
        self.null.remove_mean(self.level, z);
        dot(z, r)
    }

    fn direction(&mut self, beta: f64) {
        x_update_xpby(self.x, self.v.d, self.v.z, self.pending, beta);
        self.pending = 0.0;
    }

    fn finish(&mut self) {
        if self.pending != 0.0 {
            x_update(self.x, self.v.d, self.pending);
            self.pending = 0.0;
        }
    }

    fn true_residual(&mut self) -> f64 {
        (self.true_residual)(self.x, self.v.r)
    }
}

/// Solve `problem` (see [`PoissonProblem`]) from the warm start `x`; on entry `v.r` already holds
/// the warm start's residual. `precond(r, z, scratch)` writes `z ≈ A⁻¹ r` (a fixed SPD linear
/// map), may use `scratch`, and returns `z·r` (deterministic); on a singular system `z` is
/// projected afterwards and `z·r` recomputed here.
pub(crate) fn solve<R: Fn(&[f64], &mut [f32]) -> f64>(
    problem: &PoissonProblem<'_, R>,
    x: &mut [f64],
    v: CgVectors<'_>,
    precond: impl FnMut(&[f32], &mut [f32], &mut [f32]) -> f64,
) -> SolveStats {
    let mut sys = PressureCg {
        level: problem.level,
        null: problem.null,
        x,
        v,
        true_residual: &problem.true_residual,
        precond,
        pending: 0.0,
    };
    let control = CgControl {
        rr0: problem.rr0,
        bnorm: problem.bnorm,
        tol: problem.tol,
        max_iterations: problem.max_iterations,
        verify: true,
        at_least_one: false,
    };
    linalg::solve(&mut sys, &control)
}
