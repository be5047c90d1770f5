//! The implicit contact response's set-up for a step: which fibers take it (those with a contact
//! candidate), which keep it in the last pass (the fibers stiff in bending) and the common scale of
//! each group of fibers joined by contacts that keeps every contact from overshooting (see
//! [`super::implicit`]).

use super::response::Surface;
use super::ContactWorkspace;
use crate::fibers::FiberSet;

/// Before the last pass of the implicit response: per fiber, whether it is stiff in bending at this
/// step, `ω·dt > 1` for its fastest bending mode `ω = √(6 EI / (μ ℓ⁴))` (a particle displaced
/// between its two neighbours, ℓ the shortest rest length); a stiff fiber keeps its implicit
/// compliances, the others take their particles' masses. Moving a stiff fiber's contact
/// particles alone would kink it and store elastic energy that the next step releases as motion,
/// of order `overlap / dt`; a soft fiber bends there without storing much.
pub(super) fn last_pass_weights(fibers: &FiberSet, dt: f32, ws: &mut ContactWorkspace) {
    let nf = fibers.fiber_count();
    ws.stiff.clear();
    ws.stiff.extend((0..nf).map(|f| {
        let mat = &fibers.materials[f];
        let r = fibers.fiber_range(f);
        let segs = if fibers.is_closed(f) {
            r.len()
        } else {
            r.len().saturating_sub(1)
        };
        let l = fibers.rest_length[r.start..r.start + segs]
            .iter()
            .copied()
            .fold(f32::INFINITY, f32::min);
        let omega = (6.0 * mat.bending_stiffness / (mat.linear_density * l.powi(4))).sqrt();
        ws.active.get(f).copied().unwrap_or(false) && omega * dt > 1.0
    }));
    for f in 0..nf {
        if ws.stiff[f] {
            continue;
        }
        ws.implicit.keep_masses(f);
        for i in fibers.fiber_range(f) {
            let w = ws.inv_mass[i];
            ws.comp[i] = [w, w, w, 0.0, 0.0, 0.0];
            if let Some(c) = ws.next.get_mut(i) {
                *c = [0.0; 9];
            }
        }
    }
}

/// The fibers with a contact candidate, to be factored for the implicit response when a
/// contact first needs them.
pub(super) fn prepare_implicit(
    fibers: &FiberSet,
    pairs: &[(u32, u32)],
    surfaces: &[(u32, Surface)],
    ws: &mut ContactWorkspace,
) {
    ws.active.clear();
    ws.active.resize(fibers.fiber_count(), false);
    for &(i, j) in pairs {
        ws.active[ws.segments[i as usize].fiber as usize] = true;
        ws.active[ws.segments[j as usize].fiber as usize] = true;
    }
    for &(i, _) in surfaces {
        ws.active[ws.fiber_of[i as usize] as usize] = true;
    }
    ws.next.clear();
    ws.next.resize(fibers.pos.len(), [0.0; 9]);
    ws.implicit.begin(fibers, &ws.active);
    ws.use_next = true;
}

/// Scale the implicit response of each group of fibers joined by contacts (a common factor keeps
/// their impulses equal and opposite) so that no constraint of the last sweep moves along its
/// normal by more than the projection predicted: the per-particle compliances ignore the coupling
/// of contacts through a fiber (many contacts along a stiff fiber move it as a whole, further than
/// each alone would), and an overshoot would restitute energy.
pub(super) fn limit_overshoot(pos: &[[f32; 3]], ws: &mut ContactWorkspace) {
    let nf = ws.fiber_of.last().map_or(0, |&f| f as usize + 1);
    ws.root.clear();
    ws.root.extend(0..nf as u32);
    fn find(root: &mut [u32], mut f: u32) -> u32 {
        while root[f as usize] != f {
            let up = root[root[f as usize] as usize];
            root[f as usize] = up;
            f = up;
        }
        f
    }
    for a in &ws.applied {
        if a.g[2] != 0.0 || a.g[3] != 0.0 {
            let (x, y) = (ws.fiber_of[a.idx[0]], ws.fiber_of[a.idx[2]]);
            let (rx, ry) = (find(&mut ws.root, x), find(&mut ws.root, y));
            ws.root[rx.max(ry) as usize] = rx.min(ry);
        }
    }
    ws.scale.clear();
    ws.scale.resize(nf, 1.0);
    for a in ws.applied.iter().filter(|a| a.g[2] != 0.0 || a.g[3] != 0.0) {
        let want = a.normal_motion(|i| [0, 1, 2].map(|k| ws.cur[i][k] - pos[i][k]));
        let got = a.normal_motion(|i| ws.delta[i]);
        if want > 0.0 && got > want {
            let r = find(&mut ws.root, ws.fiber_of[a.idx[0]]) as usize;
            ws.scale[r] = ws.scale[r].min(want / got);
        }
    }
    for f in 0..nf {
        ws.root[f] = find(&mut ws.root, f as u32);
    }
    for i in 0..pos.len() {
        let s = ws.scale[ws.root[ws.fiber_of[i] as usize] as usize];
        if s < 1.0 {
            ws.delta[i] = ws.delta[i].map(|x| x * s);
        }
    }
}
