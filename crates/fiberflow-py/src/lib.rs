//! Python bindings of fiberflow (`fiberflow._core`): conversions and forwarding only.
//!
//! Arrays leave as NumPy copies in C order, indexed `[i, j, k]` (x fastest in the core's flat
//! layout, so the copy transposes): `u` is `(nx+1, ny, nz)`, `v` `(nx, ny+1, nz)`, `w`
//! `(nx, ny, nz+1)`, pressure `(nx, ny, nz)`, all float32, SI units. `step` releases the GIL.
//! Scene problems raise `SceneError` (a `ValueError`), runtime blow-ups `SimulationError`
//! (a `RuntimeError`), each with the one-line message the CLI prints.

mod sim;

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    _core,
    SceneError,
    PyValueError,
    "A scene file or dict is invalid (one-line message naming key and line)."
);
create_exception!(
    _core,
    SimulationError,
    PyRuntimeError,
    "The simulation blew up or failed at run time."
);

/// The JSON Schema of the scene format.
#[pyfunction]
fn schema_json() -> String {
    fiberflow_scene::schema_json()
}

/// Validate a TOML scene without allocating the simulation; returns a summary dict.
#[pyfunction]
#[pyo3(signature = (text, source = "<string>"))]
fn check_toml(py: Python<'_>, text: &str, source: &str) -> PyResult<PyObject> {
    let (_, built) = fiberflow_scene::load_toml(text, source).map_err(|e| SceneError::new_err(e.to_string()))?;
    sim::summary(py, &built)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add_class::<sim::Simulation>()?;
    m.add_class::<sim::Fluid>()?;
    m.add_class::<sim::Fibers>()?;
    m.add_class::<sim::Tracers>()?;
    m.add_function(wrap_pyfunction!(schema_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_toml, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
