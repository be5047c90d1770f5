//! The `[contact]` table and the material's `friction` reach the core's contact parameters; without
//! the table contact is off; out-of-range values are rejected with their key.
use fiberflow_core::fibers::contact::ContactResponse;
use fiberflow_scene::load_toml;

const BASE: &str = "[domain]\nsize = [0.1, 0.1, 0.1]\nresolution = [8, 8, 8]\n[time]\ndt = 0.01\nend = 1.0\n";

#[test]
fn contact_table_sets_the_core_contact_parameters() {
    let (_, b) = load_toml(BASE, "a.toml").unwrap();
    assert!(!b.params.fibers.contact.enabled);
    let text = format!(
        "{BASE}[contact]\nenabled = true\nself_collision = false\nfriction = 0.6\nthickness = 1e-4\nexclusion = 3\n\
         obstacle_friction = [0.9]\nresponse = \"projection\"\npasses = 3\n[[fibers]]\ntype = \"strand\"\nstart = [0.05, 0.01, 0.05]\n\
         direction = [0, 1, 0]\nlength = 0.05\nparticles = 6\n[fibers.material]\nfriction = 0.2\n"
    );
    let (_, b) = load_toml(&text, "b.toml").unwrap();
    let c = &b.params.fibers.contact;
    assert!(c.enabled && !c.self_collision);
    assert_eq!(
        (c.friction, c.thickness, c.exclusion, c.obstacle_friction.as_slice()),
        (0.6, 1e-4, 3, &[0.9f32][..])
    );
    assert_eq!((c.response, c.passes), (ContactResponse::Projection, 3));
    assert_eq!(b.fiber_set.materials[0].friction, Some(0.2));
    let (_, d) = load_toml(&format!("{BASE}[contact]\nenabled = true\n"), "d.toml").unwrap();
    assert_eq!(
        (d.params.fibers.contact.response, d.params.fibers.contact.passes),
        (ContactResponse::Implicit, 4)
    );
}

#[test]
fn out_of_range_contact_values_name_their_key() {
    for (bad, key) in [
        ("friction = -1.0", "contact.friction"),
        ("exclusion = 0", "contact.exclusion"),
        ("passes = 0", "contact.passes"),
    ] {
        let e = load_toml(&format!("{BASE}[contact]\n{bad}\n"), "c.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{e}");
    }
}
