//! The backward-Euler system of one component as a [`CgSystem`] of the fluid's one PCG
//! ([`crate::fluid::linalg`]), Jacobi-preconditioned, three fused passes per iteration with
//! deterministic chunked sums: `q = A d` with `d·q`; `x += λd`, `r −= λq` with `r·z` and `r·r`
//! (`z = r/D` is never stored); `d = z + β d`.

use super::*;
use crate::fluid::linalg::{self, CgControl, CgSystem};

/// Entries per chunk of the fused CG passes' sums.
pub(super) const CHUNK: usize = 8192;

/// `q = b = u* + α R` ([`rhs_row`]), `u*` = `x`.
pub(super) fn assemble_rhs(sys: &System, x: &[f32], q: &mut [f32]) {
    q.par_chunks_mut(sys.s[0])
        .enumerate()
        .for_each(|(row, qrow)| rhs_row(sys, x, row, qrow));
}

/// One component's system, its iterate and vectors, and `r·z` of the last pass that produced it.
struct ComponentCg<'s, 'a> {
    sys: &'s System<'a>,
    x: &'s mut [f32],
    r: &'s mut [f32],
    d: &'s mut [f32],
    q: &'s mut [f32],
    rz: f64,
}

impl CgSystem for ComponentCg<'_, '_> {
    /// `d = z = r/D` (the start: the pass that formed `r` formed `d` and `r·z` too).
    fn restart(&mut self) -> f64 {
        self.rz
    }

    fn apply_dot(&mut self) -> f64 {
        apply(self.sys, self.d, self.q)
    }

    fn step(&mut self, alpha: f64) -> f64 {
        let (sys, step) = (self.sys, alpha as f32);
        let (d, q) = (&*self.d, &*self.q);
        let [rz, rr, _] = totals(&map_chunks_mut2(self.x, self.r, CHUNK, |start, xs, rs| {
            let mut acc = [0.0f64; 3];
            for (o, f) in (start..start + xs.len()).enumerate() {
                xs[o] += step * d[f];
                let ri = rs[o] - step * q[f];
                rs[o] = ri;
                acc[0] += ri as f64 * ri as f64 * sys.inv_diag(f) as f64;
                acc[1] += ri as f64 * ri as f64;
            }
            acc
        }));
        self.rz = rz;
        rr
    }

    /// `r·z` of the last [`CgSystem::step`] (`z = r/D` is formed where it is read).
    fn precondition(&mut self) -> f64 {
        self.rz
    }

    fn direction(&mut self, beta: f64) {
        let (sys, r, beta) = (self.sys, &*self.r, beta as f32);
        self.d
            .par_iter_mut()
            .enumerate()
            .for_each(|(f, di)| *di = r[f] * sys.inv_diag(f) + beta * *di);
    }

    fn finish(&mut self) {}

    /// Not needed: the viscosity's solve trusts its recursive residual (and `q`, which held `b`,
    /// now holds `A d`); returns that.
    fn true_residual(&mut self) -> f64 {
        let r = &*self.r;
        r.iter().map(|&v| v as f64 * v as f64).sum()
    }
}

/// Jacobi-preconditioned CG from `x = u*`; `r`, `d` and `q` are its vectors (`q` holds `b` on
/// entry and is reused for `A d`). At least one iteration is taken (as the Jacobi path always
/// sweeps once): a warm start whose residual is already under the tolerance would otherwise skip
/// the diffusion step altogether, and a slow approach to a steady state would freeze there.
/// Returns the iterations.
pub(super) fn cg_solve(
    sys: &System,
    params: &ViscosityParams,
    q: &mut [f32],
    x: &mut [f32],
    r: &mut [f32],
    d: &mut [f32],
) -> SimResult<usize> {
    // r = b − A x, d = z = r/D; sums ‖b‖², r·z, ‖r‖².
    apply(sys, x, r);
    let [bb, rz, rr] = totals(&map_chunks_mut2(r, d, CHUNK, |start, rs, ds| {
        let mut acc = [0.0f64; 3];
        for (o, f) in (start..start + rs.len()).enumerate() {
            let ri = q[f] - rs[o];
            let zi = ri * sys.inv_diag(f);
            rs[o] = ri;
            ds[o] = zi;
            acc[0] += q[f] as f64 * q[f] as f64;
            acc[1] += ri as f64 * zi as f64;
            acc[2] += ri as f64 * ri as f64;
        }
        acc
    }));
    let bnorm = bb.sqrt();
    if bnorm == 0.0 {
        return Ok(0);
    }
    let control = CgControl {
        rr0: rr,
        bnorm,
        tol: params.tolerance,
        max_iterations: params.max_iterations,
        verify: false,
        at_least_one: true,
    };
    let mut cg = ComponentCg { sys, x, r, d, q, rz };
    let stats = linalg::solve(&mut cg, &control);
    if !stats.residual.is_finite() {
        return Err(diverged());
    }
    Ok(stats.iterations)
}
