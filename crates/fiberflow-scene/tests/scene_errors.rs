//! Errors name what the user wrote: the scene key and its line, never a core parameter path or a
//! value the conversion made (an f64 overflowing f32 is "too large for single precision" at its
//! key, not `-inf`); ranges checked by the core arrive at the scene key that set them; a dict
//! scene's errors carry no position inside the JSON the user never saw.

use fiberflow_scene::{load_json, load_toml};

const BOX: &str = "[domain]\nsize = [0.1, 0.1, 0.1]\nresolution = [8, 8, 8]\n[time]\ndt = 0.01\nend = 1.0\n";

fn error_of(text: &str) -> String {
    match load_toml(text, "s.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            let s = e.to_string();
            assert!(!s.contains('\n'), "{s}");
            s
        }
    }
}

#[test]
fn a_size_that_overflows_single_precision_names_domain_size_and_its_line() {
    let e = error_of("[domain]\nsize = [1e300, 1e300, 1e300]\nresolution = [8, 8, 8]\n[time]\ndt = 0.01\nend = 1.0\n");
    assert!(
        e.starts_with("s.toml:2:1: domain.size: too large for single precision"),
        "{e}"
    );
    assert!(!e.contains("grid.dx") && !e.contains("inf"), "{e}");
}

#[test]
fn a_finite_gravity_that_overflows_single_precision_is_reported_at_its_key() {
    let e = error_of(&format!("{BOX}[fiber_dynamics]\ngravity = [0.0, -1e300, 0.0]\n"));
    assert!(
        e.starts_with("s.toml:8:1: fiber_dynamics.gravity: too large for single precision"),
        "{e}"
    );
}

#[test]
fn ranges_checked_by_the_core_are_reported_at_the_scene_key_and_line() {
    let cases = [
        (
            "[solver]\nsor_omega = 2.5\n",
            "s.toml:8:1: solver.sor_omega: must be in (0, 2) (got 2.5)",
        ),
        (
            "[solver]\ntolerance = -1.0\n",
            "s.toml:8:1: solver.tolerance: must be > 0 (got -1)",
        ),
        (
            "[solver]\nviscosity_max_iterations = 0\n",
            "s.toml:8:1: solver.viscosity_max_iterations: must be ≥ 1 (got 0)",
        ),
        (
            "[fiber_dynamics]\npenalty_stiffness = -3.0\n",
            "s.toml:8:1: fiber_dynamics.penalty_stiffness: must be ≥ 0 (got -3)",
        ),
        (
            "[fiber_dynamics]\nintegrator = \"explicit\"\nsubsteps = 0\n",
            "s.toml:9:1: fiber_dynamics.substeps: must be 1 to 10000 (got 0)",
        ),
        (
            "[solver]\nblowup_factor = -1.0\n",
            "s.toml:8:1: solver.blowup_factor: must be ≥ 0 (got -1)",
        ),
        (
            "[solver]\nspeed_scale = -0.5\n",
            "s.toml:8:1: solver.speed_scale: must be ≥ 0 (got -0.5)",
        ),
        (
            "[fluid]\ndensity = nan\n",
            "s.toml:8:1: fluid.density: must be > 0 (got NaN)",
        ),
        (
            "[boundaries]\nx_min = { type = \"inflow\", speed = inf }\n",
            "s.toml:8:28: boundaries.x_min.speed: must be finite (got inf)",
        ),
        (
            "[coupling]\nmethod = \"immersed_boundary\"\nib_iterations = 0\n",
            "s.toml:9:1: coupling.ib_iterations: must be in 1..=100 (got 0)",
        ),
        (
            "[coupling]\nib_spacing = 3.0\n",
            "s.toml:8:1: coupling.ib_spacing: must be in (0, 2] cells (got 3)",
        ),
        (
            "[[obstacles]]\ntype = \"sphere\"\ncenter = [0.05, 0.05, 0.05]\nradius = -0.01\n",
            "s.toml:10:1: obstacles[0].radius: must be > 0 (got -0.01)",
        ),
    ];
    for (extra, want) in cases {
        assert_eq!(error_of(&format!("{BOX}{extra}")), want);
    }
    let e = error_of(&format!("{BOX}[boundaries]\nx_min = {{ type = \"periodic\" }}\n"));
    assert!(
        e.starts_with("s.toml:7:2: boundaries.x_max: periodic must be set on both faces"),
        "{e}"
    );
}

#[test]
fn fiber_material_ranges_are_reported_at_the_material_key() {
    let fiber = "[[fibers]]\ntype = \"strand\"\nstart = [0.05, 0.01, 0.05]\ndirection = [0, 1, 0]\nlength = 0.05\nparticles = 8\n";
    let e = error_of(&format!("{BOX}{fiber}material = {{ bending_stiffness = -1.0 }}\n"));
    assert_eq!(
        e,
        "s.toml:13:14: fibers[0].material.bending_stiffness: must be ≥ 0 (got -1)"
    );
    let e = error_of(&format!(
        "{BOX}{fiber}material = {{ drag_law = \"cylinder\", tangential_drag_coefficient = -0.01 }}\n"
    ));
    assert_eq!(
        e,
        "s.toml:13:37: fibers[0].material.tangential_drag_coefficient: must be ≥ 0 (got -0.01)"
    );
    let e = error_of(&format!("{BOX}{fiber}material = {{ radius = 1e-50 }}\n"));
    assert!(
        e.contains("fibers[0].material.radius: too small for single precision"),
        "{e}"
    );
}

#[test]
fn a_tracer_region_outside_the_domain_is_refused_at_its_key() {
    let e = error_of(&format!(
        "{BOX}[tracers]\ncount = 10\nsource = \"region\"\nregion_min = [0.5, 0.5, 0.5]\nregion_max = [0.6, 0.6, 0.6]\n"
    ));
    assert!(
        e.starts_with("s.toml:10:1: tracers.region_min: the tracer region must lie inside the domain"),
        "{e}"
    );
}

#[test]
fn nan_in_a_dict_scene_names_the_key_and_no_json_position() {
    // `json.dumps` writes NaN and infinities as bare words.
    let json = r#"{"domain": {"size": [0.1, 0.1, 0.1], "resolution": [8, 8, 8]}, "fluid": {"viscosity": NaN}, "time": {"dt": 0.01, "end": 1.0}}"#;
    let e = load_json(json, "<dict>").unwrap_err().to_string();
    assert_eq!(e, "<dict>: fluid.viscosity: must be a finite number (got NaN)");
    let json =
        r#"{"domain": {"size": [0.1, 0.1, 0.1], "resolution": [8, 8, 8]}, "time": {"dt": 0.01, "end": -Infinity}}"#;
    let e = load_json(json, "<dict>").unwrap_err().to_string();
    assert_eq!(e, "<dict>: time.end: must be a finite number (got -Infinity)");
    let json =
        r#"{"domain": {"size": [0.1, 0.1, 0.1], "resolution": [8, 8, 8]}, "time": {"dt": 0.01, "end": 1.0, "fsp": 3}}"#;
    let e = load_json(json, "<dict>").unwrap_err().to_string();
    assert!(e.contains("fsp") && !e.contains("column"), "{e}");
}

const KELP: &str = "[domain]\nsize = [0.1, 0.1, 0.1]\nresolution = [8, 8, 8]\n[time]\ndt = 0.01\nend = 1.0\n\
[[fibers]]\ntype = \"grid\"\nroot_min = [0.02, 0.02, 0.0]\nroot_max = [0.08, 0.08, 0.0]\ncount = [3, 3]\n\
direction = [0.0, 0.0, 1.0]\nlength = 0.04\nparticles = 5\n[fibers.material]\nradius = 2e-4\nbending_stiffness = 1e-7\n";

#[test]
fn a_misspelt_key_in_a_fiber_material_is_named_in_full_at_its_own_line() {
    let e = error_of(&KELP.replace("bending_stiffness", "bendng_stiffness"));
    assert_eq!(
        e,
        "s.toml:17:1: fibers[0].material.bendng_stiffness: unknown key; did you mean `bending_stiffness`?"
    );
}

#[test]
fn a_list_of_the_wrong_length_names_its_key_and_both_lengths() {
    let e = error_of(&KELP.replace("count = [3, 3]", "count = [5, 5, 5]"));
    assert_eq!(e, "s.toml:11:1: fibers[0].count: expected 2 values, got 3");
}

#[test]
fn a_wrong_type_is_said_in_plain_words() {
    let e = error_of(&KELP.replace("radius = 2e-4", "radius = \"water\""));
    assert_eq!(
        e,
        "s.toml:16:1: fibers[0].material.radius: expected a number, got the string \"water\""
    );
    let e = error_of(&format!("{BOX}[fluid]\nviscosity = \"water\"\n"));
    assert_eq!(
        e,
        "s.toml:8:1: fluid.viscosity: expected a number, got the string \"water\""
    );
}

#[test]
fn errors_inside_a_drive_of_a_fiber_reach_the_drive_key() {
    let text = format!(
        "{}drive = [{{ type = \"sinusoid\", amplitude = [0.0, 0.01, 0.0], frequncy = 2.0 }}]\n",
        KELP.split("[fibers.material]").next().unwrap()
    );
    let e = error_of(&text);
    assert_eq!(
        e,
        "s.toml:15:61: fibers[0].drive[0].frequncy: unknown key; did you mean `frequency`?"
    );
    let e = error_of(&KELP.replace("type = \"grid\"", "type = \"gird\""));
    assert!(
        e.starts_with("s.toml:8:") && e.contains("fibers[0].type: unknown value \"gird\"; expected one of explicit,"),
        "{e}"
    );
}

#[test]
fn a_missing_key_of_a_fiber_is_named_with_the_fiber() {
    let e = error_of(&KELP.replace("length = 0.04\n", ""));
    assert_eq!(e, "s.toml:7:1: fibers[0]: missing required key `length`");
}

#[test]
fn the_coupling_method_key_selects_the_immersed_boundary() {
    use fiberflow_core::coupling::CouplingMethod;
    let (_, s) = load_toml(
        &format!("{BOX}[coupling]\nmethod = \"immersed_boundary\"\nib_iterations = 7\nib_spacing = 0.75\n"),
        "s.toml",
    )
    .unwrap();
    let c = &s.params.coupling;
    assert_eq!(c.method, CouplingMethod::ImmersedBoundary);
    assert_eq!((c.immersed_boundary.iterations, c.immersed_boundary.spacing), (7, 0.75));
    let (_, d) = load_toml(BOX, "s.toml").unwrap();
    assert_eq!(d.params.coupling.method, CouplingMethod::Drag);
}
