//! With contact on (fiber–fiber, self collision, walls, an obstacle) a coupled run of a dense strand
//! bundle in water (one-way drag) gives bitwise-identical fibers on 1, 2 and 3 rayon threads, and the strands
//! do touch.
use fiberflow_core::coupling::CouplingMode;
use fiberflow_core::fibers::contact::ContactParams;
use fiberflow_core::fibers::FiberMaterial;
use fiberflow_core::grid::{GridDims, Obstacle};
use fiberflow_core::{SimParams, Simulation};

fn run(threads: usize) -> (Vec<[f32; 3]>, Vec<[f32; 3]>, usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut p = SimParams::new(GridDims::new(16, 16, 16, 1.0 / 16.0));
        p.obstacles.push(Obstacle::Sphere {
            center: [0.5, 0.45, 0.5],
            radius: 0.1,
        });
        p.fibers.gravity = [0.0, -9.81, 0.0];
        p.fibers.contact = ContactParams {
            enabled: true,
            ..Default::default()
        };
        p.coupling.mode = CouplingMode::OneWay;
        let mut sim = Simulation::new(p).unwrap();
        let mat = FiberMaterial {
            bending_stiffness: 1e-8,
            ..Default::default()
        };
        // 6 × 6 strands 0.45 mm apart (less than two radii), falling onto the sphere and each other.
        sim.state
            .fibers
            .add_strand_grid(
                [0.46, 0.7, 0.46],
                [1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0],
                [6, 6],
                4.5e-4,
                [0.3, -1.0, 0.1],
                0.3,
                24,
                mat,
                true,
            )
            .unwrap();
        let mut contacts = 0;
        for _ in 0..20 {
            contacts += sim.step(0.01).unwrap().contacts;
        }
        (sim.state.fibers.pos.clone(), sim.state.fibers.vel.clone(), contacts)
    })
}

#[test]
fn contact_runs_are_bitwise_identical_on_one_two_and_three_threads() {
    let (x1, v1, c1) = run(1);
    assert!(c1 > 100, "only {c1} contacts");
    for t in [2, 3] {
        let (x, v, c) = run(t);
        assert_eq!(c, c1, "{t} threads");
        let same = |a: &[[f32; 3]], b: &[[f32; 3]]| {
            a.iter()
                .flatten()
                .zip(b.iter().flatten())
                .all(|(p, q)| p.to_bits() == q.to_bits())
        };
        assert!(same(&x, &x1) && same(&v, &v1), "{t} threads differ from one");
    }
}
