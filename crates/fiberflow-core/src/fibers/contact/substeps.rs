//! Contact substeps (see "No tunnelling" in [`super`]): how many a step takes, and the
//! candidates' positions at each, replayed along the step's straight-line motion.

use super::response::Surface;
use super::ContactWorkspace;
use rayon::prelude::*;

/// Contact substeps for the step: enough that between two projections no candidate capsule pair
/// moves relative to itself, and no particle with a candidate surface moves, by more than
/// `r_min / 2`; at least 1, at most `max_substeps`. Two points, one on each segment, move
/// relative to each other by at most the largest relative displacement of an end of one and an
/// end of the other (the norm is convex in the segment parameters), so that bound is taken per
/// pair. Particles without a candidate constraint, and the common motion of a pair, need no
/// substep.
pub(super) fn substep_count(
    pos: &[[f32; 3]],
    start: &[[f32; 3]],
    quads: &[[u32; 4]],
    surfaces: &[(u32, Surface)],
    r_min: f32,
    max_substeps: u32,
) -> usize {
    let disp = |i: u32| {
        let i = i as usize;
        [0, 1, 2].map(|a| pos[i][a] - start[i][a])
    };
    let pair = quads
        .par_iter()
        .map(|q| {
            let u = q.map(disp);
            let rel = |i: usize, j: usize| crate::fibers::dist(u[i], u[j]);
            rel(0, 2).max(rel(0, 3)).max(rel(1, 2)).max(rel(1, 3))
        })
        .reduce(|| 0.0, f32::max);
    let surface = surfaces
        .iter()
        .map(|&(i, _)| crate::fibers::dist(pos[i as usize], start[i as usize]))
        .fold(0.0f32, f32::max);
    let need = pair.max(surface) / (0.5 * r_min);
    (need.ceil() as usize).clamp(1, max_substeps as usize)
}

/// Substep `k` of `substeps`: the candidates' positions on the step's straight-line motion from
/// `ws.start` to `pos`, plus the corrections so far; with `carried`, the constraints of every
/// particle that moved are due in the next sweep.
pub(super) fn replay(pos: &[[f32; 3]], k: usize, substeps: usize, carried: bool, ws: &mut ContactWorkspace) {
    let (frac, start) = (k as f32 / substeps as f32, &ws.start);
    // Only the particles of candidate constraints are read.
    for &i in &ws.candidates {
        let i = i as usize;
        let last = ws.cur[i];
        // Friction takes the motion over the substep from the (replayed) step's start.
        ws.prev[i] = if k == 1 { start[i] } else { last };
        let base = if k == substeps {
            pos[i]
        } else {
            [0, 1, 2].map(|a| start[i][a] + frac * (pos[i][a] - start[i][a]))
        };
        ws.cur[i] = [0, 1, 2].map(|a| base[a] + ws.delta[i][a]);
        ws.moved[i] += crate::fibers::dist(ws.cur[i], last);
        if carried && ws.cur[i] != last {
            ws.sweeps.touch(i);
        }
    }
}
