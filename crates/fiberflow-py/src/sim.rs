//! `fiberflow.Simulation`: a core simulation with the scene it came from, behind a lock. Every
//! method takes the lock without waiting; a call while another thread steps raises
//! `RuntimeError("simulation is busy: …")`. `step` and `run` release the GIL and check for
//! Ctrl-C every few tens of milliseconds.

use crate::convert;
use crate::views::{Fibers, Fluid, Tracers};
use crate::{SceneError, SimulationError};
use fiberflow_core::fiber_loads::BluffBody;
use fiberflow_core::session::check_threads;
use fiberflow_core::{Checkpoint, Session, SimError, Simulation as CoreSim};
use fiberflow_scene::convert::report::DomainSummary;
use fiberflow_scene::format::{ObstacleSpec, PressureSolverKind, Scene};
use fiberflow_scene::{convert::MAX_TRACERS, Built};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use pythonize::pythonize;
use std::sync::{Mutex, MutexGuard, TryLockError};
use std::time::Duration;

/// Longest stretch of stepping between two checks for Ctrl-C.
const SIGNAL_CHECK: Duration = Duration::from_millis(50);

pub fn sim_err(e: SimError) -> PyErr {
    match e {
        SimError::InvalidParameter(m) => PyValueError::new_err(m),
        other => SimulationError::new_err(other.to_string()),
    }
}

fn scene_err(e: impl ToString) -> PyErr {
    SceneError::new_err(e.to_string())
}

fn value_err(e: impl ToString) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Checkpoint bytes → the checkpoint, or a one-line ValueError naming `name`.
fn decode(data: &[u8], name: Option<&str>) -> PyResult<Checkpoint> {
    Checkpoint::from_bytes(data).map_err(|e| value_err(e.message(name)))
}

/// A running simulation built from a scene: the core's session behind a lock, and the scene.
#[pyclass(module = "fiberflow._core", frozen)]
pub struct Simulation {
    inner: Mutex<Session>,
    built: Built,
}

impl Simulation {
    fn new(scene: &Scene, built: Built, source: &str, threads: Option<usize>) -> PyResult<Self> {
        check_threads(threads).map_err(sim_err)?; // before the grids are allocated
        let mut core = CoreSim::new(built.params.clone()).map_err(|e| scene_err(format!("{source}: {e}")))?;
        core.state.fibers = built.fiber_set.clone();
        core.seed_tracers();
        let text = serde_json::to_string(scene).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let session = Session::new(core, built.dt, text, source.into(), threads);
        let session = session.map_err(|e| scene_err(format!("{source}: {e}")))?;
        Ok(Self {
            inner: Mutex::new(session),
            built,
        })
    }

    fn from_toml_text(text: &str, source: &str, threads: Option<usize>) -> PyResult<Self> {
        let (scene, built) = fiberflow_scene::load_toml(text, source).map_err(scene_err)?;
        Self::new(&scene, built, source, threads)
    }

    /// The session, or "busy" while another thread holds it. After a step that panicked the
    /// state is as the panic left it, still readable.
    pub fn lock(&self) -> PyResult<MutexGuard<'_, Session>> {
        match self.inner.try_lock() {
            Ok(s) => Ok(s),
            Err(TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(TryLockError::WouldBlock) => Err(PyRuntimeError::new_err(
                "simulation is busy: another thread is stepping or reading it (guard it with a lock)",
            )),
        }
    }

    /// Step `n` times in stretches of at most [`SIGNAL_CHECK`], the GIL released and the lock
    /// held during each; Ctrl-C (any pending signal handler's exception) stops between them.
    fn advance(&self, py: Python<'_>, n: u64) -> PyResult<u64> {
        let mut done = 0;
        while done < n {
            let mut s = self.lock()?;
            let s = &mut *s;
            done += py
                .allow_threads(|| s.advance(n - done, SIGNAL_CHECK))
                .map_err(sim_err)?;
            py.check_signals()?;
        }
        Ok(done)
    }
}

/// Objects a dict scene may hold that JSON does not know: NumPy scalars and arrays.
#[pyfunction]
fn json_default(obj: &Bound<'_, PyAny>) -> PyResult<PyObject> {
    let not_json = |_| {
        PyTypeError::new_err(format!(
            "a scene value of type {} is not a number, string, list or table",
            obj.get_type()
        ))
    };
    Ok(obj.getattr("tolist").map_err(not_json)?.call0()?.unbind())
}

#[pymethods]
impl Simulation {
    /// `Simulation(scene)`: `scene` is a dict (the TOML structure) or a path to a `.toml` file.
    #[new]
    #[pyo3(signature = (scene, threads = None))]
    fn py_new(py: Python<'_>, scene: &Bound<'_, PyAny>, threads: Option<usize>) -> PyResult<Self> {
        if let Ok(d) = scene.downcast::<PyDict>() {
            let kw = PyDict::new(py);
            kw.set_item("default", wrap_pyfunction!(json_default, py)?)?;
            let text: String = py.import("json")?.call_method("dumps", (d,), Some(&kw))?.extract()?;
            let (scene, built) = fiberflow_scene::load_json(&text, "<dict>").map_err(scene_err)?;
            return Self::new(&scene, built, "<dict>", threads);
        }
        Self::from_file(py, scene, threads)
    }

    /// Load a scene file.
    #[staticmethod]
    #[pyo3(signature = (path, threads = None))]
    fn from_file(py: Python<'_>, path: &Bound<'_, PyAny>, threads: Option<usize>) -> PyResult<Self> {
        let fspath = py.import("os")?.call_method1("fspath", (path,));
        let path: String = fspath
            .and_then(|p| p.extract())
            .map_err(|_| value_err("scene must be a dict or a path"))?;
        let text =
            std::fs::read_to_string(&path).map_err(|e| scene_err(format!("{path}: cannot read scene file: {e}")))?;
        Self::from_toml_text(&text, &path, threads)
    }

    /// Build from TOML text; `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>", threads = None))]
    fn from_toml(text: &str, source: &str, threads: Option<usize>) -> PyResult<Self> {
        Self::from_toml_text(text, source, threads)
    }

    /// Rebuild a simulation from `checkpoint()` bytes; `source` (e.g. the file's path) names
    /// them in error messages.
    #[staticmethod]
    #[pyo3(signature = (data, threads = None, source = None))]
    fn from_checkpoint(data: &[u8], threads: Option<usize>, source: Option<&str>) -> PyResult<Self> {
        let cp = decode(data, source)?;
        let what = source.map_or_else(|| "checkpoint".into(), |n| format!("checkpoint {n}"));
        let (scene, built) = fiberflow_scene::load_json(&cp.scene, &format!("{what} (its embedded scene)"))
            .map_err(|e| value_err(format!("{what}: its embedded scene no longer loads: {e}")))?;
        let s = Self::new(&scene, built, &cp.source, threads)?;
        let mut session = s.lock()?;
        session.scene.clone_from(&cp.scene);
        session.restore(cp).map_err(value_err)?;
        drop(session);
        Ok(s)
    }

    /// Advance `n` time steps of `dt`. Releases the GIL; Ctrl-C stops between steps.
    #[pyo3(signature = (n = 1))]
    fn step(&self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.advance(py, n).map(drop)
    }

    /// Step until simulated time `until` (s; default the scene's end), calling `callback(sim)`
    /// every `every` steps. Returns the number of steps taken. Ctrl-C interrupts between steps.
    #[pyo3(signature = (until = None, callback = None, every = 1))]
    fn run(slf: &Bound<'_, Self>, until: Option<f64>, callback: Option<PyObject>, every: u64) -> PyResult<u64> {
        if every == 0 {
            return Err(value_err("run: every must be ≥ 1"));
        }
        let (py, this) = (slf.py(), slf.get());
        let total = {
            let s = this.lock()?;
            s.steps_until(until.unwrap_or(this.built.end))
        };
        let mut done = 0;
        while done < total {
            done += this.advance(py, ((done / every + 1) * every).min(total) - done)?;
            if let Some(cb) = &callback {
                cb.call1(py, (slf,))?;
            }
        }
        Ok(done)
    }

    /// Back to the scene's initial state (parameters changed since are kept).
    fn reset(&self) -> PyResult<()> {
        self.lock()?.reset();
        Ok(())
    }
    fn _add_fibers(&self, spec: &str) -> PyResult<usize> {
        fiberflow_scene::added_fibers::add_to(&mut *self.lock()?, spec).map_err(scene_err)
    }
    /// Remove fiber `i` with its particles, pins and drives; later fibers move down by one.
    fn remove_fiber(&self, i: usize) -> PyResult<()> {
        self.lock()?.sim.remove_fiber(i).map_err(sim_err)
    }

    /// The full state as checksummed bytes: restoring them and stepping gives bitwise the same
    /// results as stepping on.
    fn checkpoint<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &self.lock()?.checkpoint_bytes()))
    }

    /// Load `checkpoint()` bytes of the same scene into this simulation.
    #[pyo3(signature = (data, source = None))]
    fn restore(&self, data: &[u8], source: Option<&str>) -> PyResult<()> {
        let cp = decode(data, source)?;
        self.lock()?.restore(cp).map_err(value_err)
    }

    /// Summary of the scene (grid, counts, memory estimate, output settings).
    fn summary(&self, py: Python<'_>) -> PyResult<PyObject> {
        convert::summary(py, &self.built)
    }
    #[getter]
    fn fluid(slf: &Bound<'_, Self>) -> Fluid {
        Fluid(slf.clone().unbind())
    }
    #[getter]
    fn fibers(slf: &Bound<'_, Self>) -> Fibers {
        Fibers(slf.clone().unbind())
    }
    #[getter]
    fn tracers(slf: &Bound<'_, Self>) -> Tracers {
        Tracers(slf.clone().unbind())
    }
    /// Figures of the last step: divergence, energy, momentum, CFL, solver stats, stage times (ms).
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.lock()?;
        convert::diagnostics(py, &s.sim, s.last_step_s)
    }

    /// `[C_D, C_L]` of fiber `fiber` under the last step's force (Python: `coefficients`): a
    /// cylinder along `axis` in a stream along `stream`, `size` its `[U (m/s), D (m), span (m)]`.
    fn _coefficients(&self, fiber: usize, stream: [f64; 3], axis: [f64; 3], size: [f64; 3]) -> PyResult<[f64; 2]> {
        let s = self.lock()?;
        let rho = s.sim.params.fluid.density as f64;
        let body = BluffBody::new(stream, axis, size[0], size[1], size[2], rho).map_err(value_err)?;
        let none = || value_err(format!("coefficients: no fiber {fiber}, or no step yet"));
        body.fiber_coefficients(&s.sim.diagnostics, fiber).ok_or_else(none)
    }

    fn __repr__(&self) -> PyResult<String> {
        let s = self.lock()?;
        let (g, st) = (s.sim.params.grid, &s.sim.state);
        Ok(format!(
            "<fiberflow.Simulation '{}' {}×{}×{} dx={} m, t={:.4} s, step {}>",
            self.built.name, g.n[0], g.n[1], g.n[2], g.dx, st.time, st.step
        ))
    }
}

properties! { Simulation, |this, b, py| Ok::<_, PyErr>(&this.built);
    /// The scene's name.
    name: b.name.as_str();
    description: b.description.as_str();
    /// Scene end time (s).
    end_time: b.end;
    /// Output frames per simulated second.
    fps: b.fps;
    steps_per_frame: b.steps_per_frame;
    /// Frames of a full run (initial frame included).
    frames: b.frames;
    /// Output settings of the scene: formats, dir, fluid, video_size.
    output: convert::output(py, b)?;
}

properties! { Simulation, |this, s, py| this.lock();
    /// Simulated time (s), the shortest decimal of its float32 value (0.24, not 0.2399999946).
    time: convert::decimal(s.sim.state.time as f32);
    /// Steps taken.
    step_count: s.sim.state.step;
    /// Time step (s): > 0 and representable in float32.
    dt: s.dt() => set_dt(dt: f64) s.set_dt(dt).map_err(sim_err);
    /// Where the scene came from (a path, `<dict>` or `<string>`).
    source: s.source.as_str();
    /// The scene as a dict (defaults filled in).
    scene: py.import("json")?.call_method1("loads", (s.scene.as_str(),))?;
    /// Threads used by `step`.
    threads: s.threads();
    /// Measured heap bytes of the fluid state and solver workspace.
    memory_bytes: s.sim.fluid_bytes();
    /// `dict(size=(Lx,Ly,Lz) m, resolution=(nx,ny,nz), dx=m)`.
    domain: pythonize(py, &DomainSummary::from(s.sim.params.grid))?;
    /// `dict(face name -> dict(type=..., ...))` for the six faces.
    boundaries: convert::boundaries(py, &s.sim.params.boundaries.faces)?;
    /// `[dict(type="box", min, max) | dict(type="sphere", center, radius)]`.
    obstacles: pythonize(py, &s.sim.params.obstacles.iter().map(ObstacleSpec::from).collect::<Vec<_>>())?;
    /// Kinematic viscosity ν (m²/s), ≥ 0.
    viscosity: convert::decimal(s.sim.params.fluid.viscosity)
        => set_viscosity(nu: f64) s.sim.set_viscosity(nu).map_err(sim_err);
    /// Relative residual tolerance of the pressure solve, in (0, 1).
    pressure_tolerance: s.sim.params.fluid.pressure.tolerance
        => set_pressure_tolerance(tol: f64) s.sim.set_pressure_tolerance(tol).map_err(sim_err);
    /// Pressure solver: "mgpcg", "pcg" or "relaxation".
    pressure_solver: PressureSolverKind::from(s.sim.params.fluid.pressure.solver).name()
        => set_pressure_solver(name: &str) {
        s.sim.params.fluid.pressure.solver = PressureSolverKind::parse(name).map_err(value_err)?.into();
        Ok(())
    };
    /// Largest |speed| (m/s) over the inflow faces; setting it scales every inflow face (signs
    /// kept). None when the scene has no inflow.
    inflow_speed: s.sim.inflow_speed().map(convert::decimal)
        => set_inflow_speed(speed: f64) s.sim.set_inflow_speed(speed).map_err(sim_err);
    /// Drag coefficient c (kg/s per particle) of the fiber–fluid coupling: the constant-law c of
    /// the first fiber, or for slender-body fibers the equivalent normal drag per particle ξ⊥·ℓ;
    /// setting it puts every fiber on the constant law with that c. None without fibers.
    coupling_coefficient: {
        let (f, fl) = (&s.sim.state.fibers, &s.sim.params.fluid);
        (f.fiber_count() > 0).then(|| convert::decimal(f.drag_coefficient(0, fl.density * fl.viscosity)))
    } => set_coupling_coefficient(c: f64) s.sim.set_uniform_drag(c).map_err(sim_err);
    /// Bending stiffness EI (N·m²) of the first fiber; setting it sets every fiber's. None
    /// without fibers.
    fiber_stiffness: s.sim.state.fibers.materials.first().map(|m| convert::decimal(m.bending_stiffness))
        => set_fiber_stiffness(ei: f64) s.sim.set_bending_stiffness(ei).map_err(sim_err);
    /// Number of tracer markers; setting it reseeds them all.
    tracer_count: s.sim.params.tracers.count => set_tracer_count(n: i64) match usize::try_from(n) {
        Ok(n) if n as i64 <= MAX_TRACERS => { s.sim.set_tracer_count(n); Ok(()) }
        _ => Err(value_err(format!("tracer_count must be 0 to {MAX_TRACERS} (got {n})"))),
    };
}
