//! The one preconditioned conjugate gradient of the fluid (Hestenes & Stiefel 1952; Saad,
//! *Iterative Methods for Sparse Linear Systems*, Alg. 9.1), shared by the pressure Poisson
//! system and the backward-Euler viscosity, as Jet's diffusion reuses the pressure's `pcg<>`.
//!
//! The iteration is written once, over a [`CgSystem`]: the system owns its vectors and supplies
//! the fused passes (`q = A d` with `d·q`; `r −= α q` with `‖r‖²`, `x += α d` applied now or
//! folded into the next pass over `d`; `z = M⁻¹ r` with `z·r`; `d = z + β d`), each with its own
//! deterministic chunked sums, so a system fixes the order of every reduction it takes part in.
//! [`CgControl`] says how the iteration stops:
//! - **verified** (`verify`, the pressure): when the recursively updated residual reaches the
//!   target, the true residual `b − A x` is recomputed; if f32 round-off has let the two drift
//!   apart, or the recursion stagnates near the round-off floor or grows (lost orthogonality),
//!   CG restarts from the true residual of the iterate, a mixed-precision iterative refinement.
//!   It stops when two restarts in a row no longer halve the residual. A loose target
//!   (≥ [`TRUST_RECURSIVE`]) is met on the recursive residual alone.
//! - **recursive** (the viscosity, whose strongly diagonally dominant systems converge in a few
//!   iterations): the recursive residual is trusted, a breakdown (`d·A d ≤ 0`) stops, and
//!   `at_least_one` makes a warm start already under the tolerance still take one iteration.

use crate::fluid::project::SolveStats;

/// Iterations without a new smallest recursive residual after which CG is considered stagnant.
const STALL_ITERATIONS: usize = 20;

/// Relative targets at or above this are met on the recursive residual alone, without the
/// true-residual pass: over the few iterations such a target takes, the f32 recursion drifts from
/// `b − A x` by ~1e-6·‖b‖, three decades below it.
pub(crate) const TRUST_RECURSIVE: f64 = 1e-3;

/// A symmetric positive definite system `A x = b` with a preconditioner `M ≈ A`, holding the
/// iterate `x` and the CG vectors `r` (residual), `d` (direction), `q = A d` and `z = M⁻¹ r`.
pub(crate) trait CgSystem {
    /// `z = M⁻¹ r` and `d = z` (a (re)start); returns `z·r`.
    fn restart(&mut self) -> f64;
    /// `q = A d`; returns `d·q`.
    fn apply_dot(&mut self) -> f64;
    /// `r −= α q` and `x += α d` (the latter may wait for the next pass that reads `d`);
    /// returns `‖r‖²`.
    fn step(&mut self, alpha: f64) -> f64;
    /// `z = M⁻¹ r`; returns `z·r`.
    fn precondition(&mut self) -> f64;
    /// `d = z + β d` (and any `x` update still waiting).
    fn direction(&mut self, beta: f64);
    /// Apply any `x` update still waiting.
    fn finish(&mut self);
    /// `r = b − A x` (after [`CgSystem::finish`]); returns `‖r‖²`. Only called under
    /// [`CgControl::verify`].
    fn true_residual(&mut self) -> f64;
}

/// When the iteration stops (see the module documentation).
pub(crate) struct CgControl {
    /// `‖r‖²` of the warm start (the system's `r` holds that residual on entry).
    pub rr0: f64,
    /// `‖b‖ > 0`.
    pub bnorm: f64,
    /// Relative tolerance: stop at `‖r‖ ≤ tol·‖b‖`.
    pub tol: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Check convergence on the true residual and restart on stagnation.
    pub verify: bool,
    /// Take at least one iteration unless the warm start is exact.
    pub at_least_one: bool,
}

/// Solve `A x = b` from the system's warm start.
pub(crate) fn solve(sys: &mut impl CgSystem, c: &CgControl) -> SolveStats {
    let target = c.tol * c.bnorm;
    let trust = !c.verify || c.tol >= TRUST_RECURSIVE;
    let mut rr = c.rr0;
    let mut iterations = 0usize;
    let stats = |iterations: usize, rr: f64| SolveStats {
        iterations,
        residual: rr.sqrt() / c.bnorm,
        converged: rr.sqrt() <= target,
        target: c.tol,
    };
    if rr.sqrt() <= target && !(c.at_least_one && rr > 0.0) {
        return stats(iterations, rr);
    }
    let mut restart = true;
    let mut rz = 0.0f64;
    let mut rr_is_true = true;
    let mut best = rr;
    let mut stall = 0usize;
    let mut last_true = rr;
    let mut failed_restarts = 0usize;
    loop {
        if restart {
            rz = sys.restart();
            restart = false;
            best = rr;
            stall = 0;
        }
        if iterations >= c.max_iterations {
            break;
        }
        let dq = sys.apply_dot();
        let breakdown = dq.is_nan() || dq <= 0.0 || !rz.is_finite() || rz <= 0.0;
        if !breakdown {
            rr = sys.step(rz / dq);
            rr_is_true = false;
            iterations += 1;
            if rr < best {
                best = rr;
                stall = 0;
            } else {
                stall += 1;
            }
        }
        // Stagnation only counts near the f32 round-off floor (‖r‖ < 1e-4‖b‖): above it a plateau of
        // ‖r‖ is ordinary CG behaviour (it minimizes the energy norm, not ‖r‖).
        let near_floor = best.sqrt() < 1e-4 * c.bnorm;
        let stagnated = breakdown || (c.verify && ((near_floor && stall >= STALL_ITERATIONS) || !(rr <= 1e4 * best)));
        if rr.sqrt() <= target && trust && !stagnated {
            break;
        }
        if rr.sqrt() <= target || stagnated {
            if !c.verify {
                break;
            }
            sys.finish();
            rr = sys.true_residual();
            rr_is_true = true;
            if rr.sqrt() <= target || iterations >= c.max_iterations || !rr.is_finite() {
                break;
            }
            if stagnated && rr > 0.25 * last_true {
                // Two stagnant restarts in a row that did not halve the residual: round-off floor.
                failed_restarts += 1;
                if failed_restarts >= 2 {
                    break;
                }
            } else {
                failed_restarts = 0;
            }
            last_true = rr;
            restart = true;
            continue;
        }
        let rz_new = sys.precondition();
        let beta = rz_new / rz;
        rz = rz_new;
        sys.direction(beta);
    }
    sys.finish();
    let met_loosely = trust && rr.sqrt() <= target;
    if c.verify && !rr_is_true && !met_loosely {
        rr = sys.true_residual();
    }
    stats(iterations, rr)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dense SPD test system with a Jacobi preconditioner, in f64.
    struct Dense {
        a: Vec<Vec<f64>>,
        b: Vec<f64>,
        x: Vec<f64>,
        r: Vec<f64>,
        d: Vec<f64>,
        q: Vec<f64>,
        z: Vec<f64>,
    }

    fn dot(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }

    impl CgSystem for Dense {
        fn restart(&mut self) -> f64 {
            let rz = self.precondition();
            self.d.clone_from(&self.z);
            rz
        }
        fn apply_dot(&mut self) -> f64 {
            self.q = self.a.iter().map(|row| dot(row, &self.d)).collect();
            dot(&self.d, &self.q)
        }
        fn step(&mut self, alpha: f64) -> f64 {
            for i in 0..self.x.len() {
                self.x[i] += alpha * self.d[i];
                self.r[i] -= alpha * self.q[i];
            }
            dot(&self.r, &self.r)
        }
        fn precondition(&mut self) -> f64 {
            self.z = (0..self.r.len()).map(|i| self.r[i] / self.a[i][i]).collect();
            dot(&self.z, &self.r)
        }
        fn direction(&mut self, beta: f64) {
            for i in 0..self.d.len() {
                self.d[i] = self.z[i] + beta * self.d[i];
            }
        }
        fn finish(&mut self) {}
        fn true_residual(&mut self) -> f64 {
            self.r = (0..self.b.len())
                .map(|i| self.b[i] - dot(&self.a[i], &self.x))
                .collect();
            dot(&self.r, &self.r)
        }
    }

    /// The 1D Dirichlet Laplacian `tridiag(−1, 2, −1)` of size n with `b = A·x*`, `x*_i = sin(i)`:
    /// CG in exact arithmetic ends in at most n iterations; here it reaches 1e-10 in n, and the
    /// solution matches `x*`, under both stopping rules.
    #[test]
    fn cg_solves_the_discrete_laplacian_within_n_iterations() {
        let n: usize = 40;
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        if i == j {
                            2.0
                        } else if i.abs_diff(j) == 1 {
                            -1.0
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let exact: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let b: Vec<f64> = a.iter().map(|row| dot(row, &exact)).collect();
        for verify in [false, true] {
            let mut sys = Dense {
                a: a.clone(),
                b: b.clone(),
                x: vec![0.0; n],
                r: b.clone(),
                d: vec![0.0; n],
                q: vec![0.0; n],
                z: vec![0.0; n],
            };
            let control = CgControl {
                rr0: dot(&b, &b),
                bnorm: dot(&b, &b).sqrt(),
                tol: 1e-10,
                max_iterations: 200,
                verify,
                at_least_one: true,
            };
            let stats = solve(&mut sys, &control);
            assert!(stats.converged && stats.iterations <= n, "{verify}: {stats:?}");
            let err = sys.x.iter().zip(&exact).map(|(x, e)| (x - e).abs()).fold(0.0, f64::max);
            assert!(err < 1e-8, "{verify}: max error {err}");
        }
    }
}
