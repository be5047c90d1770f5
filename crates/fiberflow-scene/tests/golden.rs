//! Golden hashes: every gallery scene and the benchmark plume, stepped from their initial state,
//! give bitwise the fields, fibers and tracers recorded below.
//!
//! A refactor must leave every hash unchanged. A change that alters the physics on purpose updates
//! the table in its own commit and says why. `GOLDEN_PRINT=1 cargo test --release --test golden --
//! --nocapture` prints the current values in the table's format.
use fiberflow_core::fluid::{AdvectionScheme, PressureSolver};
use fiberflow_core::scenes::{smoke_plume, smoke_plume_dt};
use fiberflow_core::tracers::{TracerDomain, TracerSet};
use fiberflow_core::Simulation;

/// Steps taken from the initial state before hashing.
const STEPS: u64 = 20;

/// (name, hash) for each gallery scene and the plume variants.
const GOLDEN: &[(&str, u64)] = &[
    ("cavity", 0xbe08b622c0017159),
    ("cylinder-wake", 0xd3d0aac3bdf131f8),
    ("flapping-filament", 0x4f9f14bca61c9086),
    ("hair-brush", 0xbd770a696baaa1ea),
    ("hair-in-current", 0xc542e508b1e18f1a),
    ("kelp-bed", 0x9a7ff859c091cc4f),
    ("original-box", 0x49bf5958aeb21544),
    ("rope-coil", 0xb8885b506cb4dc68),
    ("rope-drag", 0xf25675f05bcb834b),
    ("plume-semi-lagrangian", 0x14f307a1e4ec5019),
    ("plume-maccormack", 0xa42ad2d0b3d5542f),
    ("plume-bfecc-sor", 0x9f12f76490a8e644),
    ("plume-viscous-pcg", 0xc1d810554820ff5c),
];

/// FNV-1a over the bits of every value.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn word(&mut self, w: u32) {
        for b in w.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f32s(&mut self, xs: &[f32]) {
        self.word(xs.len() as u32);
        for x in xs {
            self.word(x.to_bits());
        }
    }
    fn vec3s(&mut self, xs: &[[f32; 3]]) {
        self.word(xs.len() as u32);
        for x in xs {
            for c in x {
                self.word(c.to_bits());
            }
        }
    }
}

fn hash_state(sim: &Simulation) -> u64 {
    let s = &sim.state;
    let mut h = Fnv::new();
    for c in &s.fluid.vel.c {
        h.f32s(c);
    }
    h.f32s(&s.fluid.pressure);
    h.vec3s(&s.fibers.pos);
    h.vec3s(&s.fibers.vel);
    h.vec3s(&s.tracers.pos);
    h.f32s(&s.tracers.speed);
    h.word(s.step as u32);
    h.0
}

fn gallery_scene(name: &str) -> u64 {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let (_, built) = fiberflow_scene::load_toml(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(built.params.clone()).unwrap();
    sim.state.fibers = built.fiber_set.clone();
    let tp = &sim.params.tracers;
    let dom = TracerDomain {
        flags: &sim.geometry.flags,
        bc: &sim.geometry.bc,
    };
    sim.state.tracers = TracerSet::seeded(tp.count, tp.seed, &tp.source, &dom);
    // The core applies the scene's oscillating body force itself at the start of each step.
    for _ in 0..STEPS {
        sim.step(built.dt as f32).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    hash_state(&sim)
}

fn plume(scheme: AdvectionScheme, viscosity: f32, solver: PressureSolver) -> u64 {
    let mut p = smoke_plume(24);
    p.fluid.viscosity = viscosity;
    p.fluid.advection = scheme;
    p.fluid.pressure.solver = solver;
    let mut sim = Simulation::new(p).unwrap();
    for _ in 0..STEPS {
        sim.step(smoke_plume_dt(24)).unwrap();
    }
    hash_state(&sim)
}

fn current(name: &str) -> u64 {
    match name {
        "plume-semi-lagrangian" => plume(AdvectionScheme::SemiLagrangian, 1e-3, PressureSolver::Mgpcg),
        "plume-maccormack" => plume(AdvectionScheme::MacCormack, 1e-3, PressureSolver::Mgpcg),
        // Relaxation projection and BFECC advection.
        "plume-bfecc-sor" => plume(AdvectionScheme::Bfecc, 1e-3, PressureSolver::Relaxation),
        // Strong diffusion takes the viscosity's CG path.
        "plume-viscous-pcg" => plume(AdvectionScheme::SemiLagrangian, 0.05, PressureSolver::Pcg),
        _ => gallery_scene(name),
    }
}

#[test]
fn every_gallery_scene_and_the_plume_match_their_golden_hashes() {
    let print = std::env::var_os("GOLDEN_PRINT").is_some();
    let mut wrong = Vec::new();
    for &(name, want) in GOLDEN {
        let got = current(name);
        if print {
            println!("    (\"{name}\", 0x{got:016x}),");
        }
        if got != want {
            wrong.push(format!("{name}: got 0x{got:016x}, want 0x{want:016x}"));
        }
    }
    assert!(wrong.is_empty(), "golden hashes differ:\n{}", wrong.join("\n"));
}

#[test]
fn the_golden_table_names_every_gallery_scene() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let stem = p.file_stem().unwrap().to_str().unwrap().to_string();
            assert!(GOLDEN.iter().any(|(n, _)| *n == stem), "{stem} has no golden hash");
        }
    }
}
