//! Rust values → Python dicts and arrays: the scene summary, boundaries, obstacles, the last
//! step's diagnostics, and NumPy arrays in C order `[i, j, k]` (or `(n, 3)` rows).

use fiberflow_core::grid::{Boundary, Obstacle};
use fiberflow_core::Simulation as CoreSim;
use fiberflow_scene::format::{BoundarySpec, ObstacleSpec};
use fiberflow_scene::{layout, Built};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pythonize::pythonize;

/// An `f32` as the Python float of its shortest round-tripping decimal (0.1, not 0.10000000149).
pub fn decimal(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

/// An `f32` triple as Python floats.
pub fn t3(v: [f32; 3]) -> (f64, f64, f64) {
    (decimal(v[0]), decimal(v[1]), decimal(v[2]))
}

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
    let d = PyDict::new(py);
    let g = b.params.grid;
    d.set_item("name", &b.name)?;
    d.set_item("description", &b.description)?;
    d.set_item("resolution", (g.n[0], g.n[1], g.n[2]))?;
    d.set_item("dx", decimal(g.dx))?;
    d.set_item("size", t3(g.extent()))?;
    d.set_item("cells", g.cells())?;
    for (k, v) in [("dt", b.dt), ("end", b.end), ("fps", b.fps)] {
        d.set_item(k, v)?;
    }
    d.set_item("steps_per_frame", b.steps_per_frame)?;
    d.set_item("frames", b.frames)?;
    d.set_item("fibers", b.fiber_set.fiber_count())?;
    d.set_item("particles", b.particles())?;
    d.set_item("warnings", &b.warnings)?;
    d.set_item("tracers", b.tracers.as_ref().map_or(0, |t| t.count))?;
    d.set_item("memory_estimate_bytes", b.memory_bytes)?;
    d.set_item("schemes", fiberflow_core::fluid::advect::describe(&b.params.fluid))?;
    d.set_item("output", output(py, b)?)?;
    Ok(d.into_any().unbind())
}

/// The scene's output settings: formats, dir, fluid, video_size.
pub fn output<'py>(py: Python<'py>, b: &Built) -> PyResult<Bound<'py, PyAny>> {
    Ok(pythonize(py, &b.output)?)
}

/// `face name -> dict(type=..., ...)` for the six faces, in the scene format's words.
pub fn boundaries<'py>(py: Python<'py>, faces: &[Boundary; 6]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let names = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];
    for (name, b) in names.iter().zip(faces) {
        let spec = BoundarySpec::from_core(b);
        out.set_item(name, pythonize(py, &spec)?)?;
    }
    Ok(out)
}

/// `[dict(type="box", min, max) | dict(type="sphere", center, radius)]`.
pub fn obstacles<'py>(py: Python<'py>, obstacles: &[Obstacle]) -> PyResult<Bound<'py, PyAny>> {
    let specs: Vec<ObstacleSpec> = obstacles
        .iter()
        .map(|o| match *o {
            Obstacle::Box { min, max } => ObstacleSpec::Box {
                min: min.map(decimal),
                max: max.map(decimal),
            },
            Obstacle::Sphere { center, radius } => ObstacleSpec::Sphere {
                center: center.map(decimal),
                radius: decimal(radius),
            },
        })
        .collect();
    Ok(pythonize(py, &specs)?)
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
