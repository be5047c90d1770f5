//! Rust values → Python dicts and arrays: the scene summary, boundaries, obstacles, the last
//! step's diagnostics, and NumPy arrays in C order `[i, j, k]` (or `(n, 3)` rows).

use fiberflow_core::grid::Boundary;
use fiberflow_core::Simulation as CoreSim;
pub use fiberflow_scene::convert::report::decimal;
use fiberflow_scene::format::BoundarySpec;
use fiberflow_scene::{layout, Built};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pythonize::pythonize;

/// A core-layout field of `shape` as a C-ordered float32 array indexed `[i, j, k]`.
pub fn field<'py>(py: Python<'py>, data: &[f32], shape: [usize; 3]) -> Bound<'py, PyAny> {
    let a = Array3::from_shape_vec(shape, layout::to_c_order(data, shape)).expect("the layout's length");
    a.into_pyarray(py).into_any()
}

/// Rows of three as a float32 `(n, 3)` array.
pub fn rows<'py>(py: Python<'py>, v: &[[f32; 3]]) -> Bound<'py, PyAny> {
    let a = Array2::from_shape_vec((v.len(), 3), v.iter().flatten().copied().collect()).expect("n×3");
    a.into_pyarray(py).into_any()
}

/// A 1-D array.
pub fn vector<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyAny> {
    Array1::from_vec(v).into_pyarray(py).into_any()
}

/// A summary of a built scene (used by `check`, `list`, `info`).
pub fn summary(py: Python<'_>, b: &Built) -> PyResult<PyObject> {
    Ok(pythonize(py, &b.summary())?.unbind())
}

/// The scene's output settings: formats, dir, fluid, video_size.
pub fn output<'py>(py: Python<'py>, b: &Built) -> PyResult<Bound<'py, PyAny>> {
    Ok(pythonize(py, &b.output)?)
}

/// `face name -> dict(type=..., ...)` for the six faces, in the scene format's words.
pub fn boundaries<'py>(py: Python<'py>, faces: &[Boundary; 6]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for (name, b) in ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"].iter().zip(faces) {
        out.set_item(name, pythonize(py, &BoundarySpec::from(b))?)?;
    }
    Ok(out)
}

/// The last step's figures (the core's [`fiberflow_core::Diagnostics`], the solve's and the
/// coupling's flattened into `pressure_*` and `impulse_*` keys), with the time, the step, the
/// fibers' largest strain, the stage times (ms) and the measured wall time per step `wall_s` (s).
pub fn diagnostics<'py>(py: Python<'py>, core: &CoreSim, wall_s: f64) -> PyResult<Bound<'py, PyDict>> {
    let d = pythonize(py, &core.diagnostics)?.downcast_into::<PyDict>()?;
    for (nested, prefix) in [("pressure", "pressure_"), ("coupling", "")] {
        let inner = d
            .get_item(nested)?
            .expect("a Diagnostics field")
            .downcast_into::<PyDict>()?;
        d.del_item(nested)?;
        for (k, v) in inner.iter() {
            d.set_item(format!("{prefix}{k}"), v)?;
        }
    }
    d.set_item("time", decimal(core.state.time as f32))?;
    d.set_item("step", core.state.step)?;
    d.set_item("fiber_max_strain", decimal(core.state.fibers.max_strain()))?;
    let st = PyDict::new(py);
    for (name, s) in &core.timers.last {
        st.set_item(*name, s * 1e3)?;
    }
    d.set_item("stage_ms", st)?;
    d.set_item("step_ms", core.timers.last.iter().map(|(_, s)| s).sum::<f64>() * 1e3)?;
    d.set_item("wall_ms_per_step", wall_s * 1e3)?;
    Ok(d)
}
