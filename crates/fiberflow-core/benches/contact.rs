//! Contact benchmark: the `contact` stage (broad phase, narrow phase and response) on a dense
//! tangle of free straight fibers, 32 particles each, random positions and orientations, each fiber
//! wholly inside a cube whose side grows with the count, so that every size has the same fibers per
//! volume, falling under gravity after an implicit fiber step. Prints µs per segment per step (the
//! best of the steps, and the median), the contacts per segment (mean over the steps) and a hash of
//! the final positions and velocities (equal hashes: bitwise equal results), for 8k and 127k
//! segments by default, and the ratio of the per-segment costs (linear scaling gives 1). On Linux
//! it also prints the CPU time of all threads per segment and step (mean over the steps, and over
//! those after the first, which builds the candidate list), which a machine shared with other work
//! leaves nearly unchanged where wall times are not.
//!
//! The random tangle starts with its capsules overlapping. By default its overlaps are first
//! removed with the particles held still (ten steps without gravity, velocities zeroed after each), so
//! the steps timed are those of a tangle in contact: the resting tangle. `fresh` times the tangle as
//! generated instead, whose overlaps the first step removes by setting the capsules flying apart
//! at ~0.25 m/s (every later step then takes the largest number of contact substeps).
//!
//! Run: `cargo bench -p fiberflow-core --bench contact` (optionally `-- fresh`, fiber counts such
//! as `-- 256 4096`, `implicit` or `projection` for one response only).
use fiberflow_core::fibers::contact::{resolve, ContactParams, ContactResponse, ContactWorkspace};
use fiberflow_core::fibers::forces::FiberEnvironment;
use fiberflow_core::fibers::integrate::step_uncoupled;
use fiberflow_core::fibers::FiberWorkspace;
use std::time::Instant;

#[path = "../tests/common/contact.rs"]
mod scenes;

const PARTICLES: usize = 32;
const STEPS: usize = 8;
const DT: f32 = 2e-3;
const REST_STEPS: usize = 10;

/// CPU seconds used so far by all the process's threads (Linux scheduler statistics; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    let ns: u64 = tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .sum();
    ns as f64 * 1e-9
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let counts: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let counts = if counts.is_empty() { vec![264, 4096] } else { counts };
    let fresh = args.iter().any(|a| a == "fresh");
    let responses: Vec<ContactResponse> = [
        ("implicit", ContactResponse::Implicit),
        ("projection", ContactResponse::Projection),
    ]
    .into_iter()
    .filter(|(name, _)| !args.iter().any(|a| a == "implicit" || a == "projection") || args.iter().any(|a| a == name))
    .map(|(_, r)| r)
    .collect();
    let env = FiberEnvironment {
        extent: [2.0; 3],
        periodic: [true; 3],
        obstacles: &[],
        fluid_density: 0.0,
    };
    let kind = if fresh { "fresh" } else { "resting" };
    println!("threads: {}; {kind} tangle", rayon::current_num_threads());
    for response in responses {
        println!("response {response:?}");
        run(&counts, &env, response, fresh);
    }
}

fn run(counts: &[usize], env: &FiberEnvironment, response: ContactResponse, fresh: bool) {
    let params = scenes::contact_params(
        scenes::DOWN,
        ContactParams {
            response,
            ..Default::default()
        },
    );
    let mut per_segment = Vec::new();
    for &f in counts {
        let mut fibers = scenes::tangle(f, PARTICLES);
        if !fresh {
            scenes::rest(&mut fibers, env, REST_STEPS, DT);
        }
        let segments = f * (PARTICLES - 1);
        let (mut ws, mut cws) = (FiberWorkspace::default(), ContactWorkspace::default());
        let mut times = Vec::new();
        let (mut contacts, mut substeps, mut cpu, mut cpu_later) = (0, 0, 0.0, 0.0);
        for s in 0..STEPS {
            step_uncoupled(&mut fibers, &mut ws, &params, env, s as f64 * DT as f64, DT).unwrap();
            let (t0, c0) = (Instant::now(), cpu_seconds());
            let st = resolve(&mut fibers, &ws, &params, env, DT, &mut cws);
            times.push(t0.elapsed().as_secs_f64());
            let used = cpu_seconds() - c0;
            cpu += used;
            if s > 0 {
                cpu_later += used;
            }
            contacts += st.contacts;
            substeps = substeps.max(st.substeps);
        }
        let cpu = cpu * 1e6 / (STEPS * segments) as f64;
        let cpu_later = cpu_later * 1e6 / ((STEPS - 1) * segments) as f64;
        let per_segment_contacts = contacts as f64 / (STEPS * segments) as f64;
        let hash = fibers
            .pos
            .iter()
            .chain(&fibers.vel)
            .flatten()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
                (h ^ x.to_bits() as u64).wrapping_mul(0x100_0000_01b3)
            });
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let (best, med) = (
            times[0] * 1e6 / segments as f64,
            times[times.len() / 2] * 1e6 / segments as f64,
        );
        println!(
            "{f} fibers × {PARTICLES} ({segments} segments): contact {best:.3} µs/segment/step (median {med:.3}; CPU {cpu:.3}, {cpu_later:.3} after the first step), {per_segment_contacts:.4} contacts per segment, ≤ {substeps} substeps, candidate list built {} times, hash {hash:016x}",
            cws.list_builds()
        );
        per_segment.push(cpu);
    }
    if per_segment.len() >= 2 {
        println!(
            "per-segment CPU cost, largest / smallest size: {:.2}",
            per_segment[per_segment.len() - 1] / per_segment[0]
        );
    }
}
