//! Fibers for a simulation that is already running: one `[[fibers]]` table, given as JSON, is
//! built and checked exactly as in a scene file — against the scene's domain, obstacles, time
//! and coupling kernel — by building the scene with that table as its only fiber entry.

use crate::{load_json, SceneError};
use fiberflow_core::fibers::FiberSet;
use fiberflow_core::Session;

/// The fibers of the `[[fibers]]` table `spec_json` in the scene `scene_json` (the JSON a
/// session holds); errors name the key inside the table, with `source` `add_fibers`.
pub fn added_fibers(scene_json: &str, spec_json: &str) -> Result<FiberSet, SceneError> {
    let fail = |message: String| SceneError {
        source: "add_fibers".into(),
        line: None,
        key: String::new(),
        message,
    };
    let mut scene: serde_json::Value = serde_json::from_str(scene_json).map_err(|e| fail(e.to_string()))?;
    let spec: serde_json::Value = serde_json::from_str(spec_json).map_err(|e| fail(e.to_string()))?;
    if !spec.is_object() {
        return Err(fail(
            "a fiber spec must be a table (a dict) of one [[fibers]] entry".into(),
        ));
    }
    scene["fibers"] = serde_json::Value::Array(vec![spec]);
    let (_, built) = load_json(&scene.to_string(), "add_fibers").map_err(|mut e| {
        e.key = e
            .key
            .strip_prefix("fibers[0]")
            .unwrap_or(&e.key)
            .trim_start_matches('.')
            .to_string();
        e
    })?;
    Ok(built.fiber_set)
}

/// Add the fibers of the `[[fibers]]` table `spec_json` to the running `session` (built for
/// its scene, [`added_fibers`]); returns the new fiber count.
pub fn add_to(session: &mut Session, spec_json: &str) -> Result<usize, SceneError> {
    let set = added_fibers(&session.scene, spec_json)?;
    Ok(session.sim.add_fibers(set))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cavity_scene() -> String {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/cavity.toml")).unwrap();
        serde_json::to_string(&crate::parse_toml(&text, "cavity.toml").unwrap()).unwrap()
    }

    #[test]
    fn a_strand_table_builds_its_particles_in_the_scene_domain() {
        let spec = r#"{"type": "strand", "start": [0.05, 0.05, 0.02], "direction": [0, 0, 1], "length": 0.04, "particles": 9}"#;
        let set = added_fibers(&cavity_scene(), spec).unwrap();
        assert_eq!((set.fiber_count(), set.particle_count()), (1, 9));
        assert!((set.rest_fiber_length(0) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn a_bad_key_is_named_inside_the_table() {
        let spec = r#"{"type": "strand", "start": [0.05, 0.05, 0.02], "direction": [0, 0, 1], "length": 0.04, "particles": 1}"#;
        let e = added_fibers(&cavity_scene(), spec).unwrap_err();
        assert_eq!(e.key, "particles", "{e:?}");
    }
}
