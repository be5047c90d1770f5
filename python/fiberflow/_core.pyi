"""Type stubs of the Rust extension ``fiberflow._core`` (see docs/python.md)."""

from collections.abc import Callable, Iterator, Mapping, Sequence
from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt

from ._views import Fiber

__version__: str

class SceneError(ValueError):
    """A scene is invalid; the message is one line: ``source:line:col: key: what is wrong``."""

class SimulationError(RuntimeError):
    """The simulation blew up (NaN/Inf or a speed above ``solver.blowup_speed``) or refused a step."""

def schema_json() -> str:
    """The JSON Schema (draft 7) of the scene format."""

def check_toml(text: str, source: str = "<string>") -> dict[str, Any]:
    """Validate a TOML scene without allocating it; returns a summary (see ``Simulation.summary``)."""

_F32 = npt.NDArray[np.float32]
_ArrayLike = npt.ArrayLike

class Fluid:
    """The fluid of a simulation. Arrays are C-ordered float32 copies indexed ``[i, j, k]``, SI units."""

    u: _F32
    """x-face velocity (m/s), shape (nx+1, ny, nz); face (i, j, k) sits at (i·dx, (j+½)dx, (k+½)dx). Assignable."""
    v: _F32
    """y-face velocity (m/s), shape (nx, ny+1, nz). Assignable."""
    w: _F32
    """z-face velocity (m/s), shape (nx, ny, nz+1). Assignable."""
    @property
    def pressure(self) -> _F32:
        """Cell-centred pressure (Pa), shape (nx, ny, nz)."""
    @property
    def kinetic_energy(self) -> float:
        """½ρ∫|u|² (J) of the current field."""
    def cell_field(self, name: str) -> _F32:
        """``"velocity"`` (m/s), ``"vorticity"`` (1/s), ``"divergence"`` (1/s) or ``"q_criterion"``
        (1/s²) per cell, shape (nx, ny, nz, c); ValueError for another name."""
    def cell_velocity(self) -> _F32:
        """Face velocities averaged to cell centres (m/s), shape (nx, ny, nz, 3)."""
    def vorticity(self) -> _F32:
        """ω = ∇×u (1/s) at cell centres, shape (nx, ny, nz, 3)."""
    def divergence(self) -> _F32:
        """∇·u (1/s) per cell, shape (nx, ny, nz)."""
    def q_criterion(self) -> _F32:
        """Q = ½(‖Ω‖² − ‖S‖²) (1/s²) per cell, shape (nx, ny, nz)."""
    def velocity_at(self, points: _ArrayLike) -> _F32:
        """Trilinearly interpolated velocity (m/s) at ``points`` (n, 3) m; returns (n, 3).
        Raises ValueError for a non-finite point."""
    def add_force(self, points: _ArrayLike, forces: _ArrayLike) -> None:
        """Spread point forces (N, (n, 3)) at ``points`` (m, (n, 3)) into the fluid; applied next step."""
    def set_boundary_velocity(
        self, face: str, fn: Callable[[_F32, float], _ArrayLike] | _ArrayLike
    ) -> None:
        """Make ``face`` a "velocity" face: ``fn(points (n, 3) m, t s) -> (n, 3) m/s`` called before
        every substep at ``boundary_points(face)``, or an (n, 3) array of values there."""
    def boundary_points(self, face: str) -> _F32:
        """Boundary points (m) of u, v and w on ``face``, concatenated, (n, 3)."""

class Fibers:
    """All fibers: particles in contiguous arrays; fiber f owns ``offsets[f]:offsets[f+1]``."""

    @property
    def count(self) -> int:
        """Number of fibers."""
    @property
    def particle_count(self) -> int:
        """Number of particles over all fibers."""
    @property
    def positions(self) -> _F32:
        """Particle positions (m), (n, 3); assignable (inside the domain, outside obstacles)."""
    @positions.setter
    def positions(self, value: _ArrayLike) -> None: ...
    @property
    def velocities(self) -> _F32:
        """Particle velocities (m/s), (n, 3); assignable."""
    @velocities.setter
    def velocities(self, value: _ArrayLike) -> None: ...
    @property
    def masses(self) -> _F32:
        """Particle masses (kg), (n,)."""
    @property
    def offsets(self) -> npt.NDArray[np.int64]:
        """(count+1,) int64."""
    @property
    def tension(self) -> _F32:
        """Spring tension (N) per particle, (n,)."""
    @property
    def radii(self) -> _F32:
        """Radius (m) per fiber, (count,)."""
    @property
    def constrained(self) -> npt.NDArray[np.int64]:
        """Global indices of pinned or driven particles."""
    @property
    def in_contact(self) -> npt.NDArray[np.bool_]:
        """Whether each particle touched a contact in the last step, (n,)."""
    @property
    def closed(self) -> npt.NDArray[np.bool_]:
        """Whether each fiber is closed (a ring: its last particle joined to its first), (count,)."""
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> Fiber:
        """Fiber ``i`` (negative counts from the end); IndexError out of range."""
    def __iter__(self) -> Iterator[Fiber]: ...

class Tracers:
    """Massless markers."""

    @property
    def count(self) -> int: ...
    @property
    def positions(self) -> _F32:
        """(n, 3) m."""
    @property
    def speeds(self) -> _F32:
        """(n,) m/s."""
    @property
    def ages(self) -> _F32:
        """(n,) s since seeded, respawned or released."""

class Simulation:
    """A simulation built from a scene. Not thread-safe: guard concurrent access with a lock
    (any call while another thread steps or reads it raises RuntimeError "simulation is busy: …").
    Array setters take anything NumPy converts; a wrong shape raises a one-line ValueError naming
    the attribute and the expected shape."""

    def __init__(self, scene: dict[str, Any] | str | PathLike[str], threads: int | None = None) -> None:
        """``scene``: a dict with the TOML structure (NumPy scalars and arrays allowed), or a path
        to a ``.toml`` file."""
    @staticmethod
    def from_file(path: str | PathLike[str], threads: int | None = None) -> Simulation: ...
    @staticmethod
    def from_toml(text: str, source: str = "<string>", threads: int | None = None) -> Simulation: ...
    @staticmethod
    def from_checkpoint(data: bytes, threads: int | None = None, source: str | None = None) -> Simulation:
        """Rebuild from ``checkpoint()`` bytes. Damaged bytes (any flipped bit, truncation, extra
        bytes) raise ValueError "checkpoint <source> is corrupt: …"; ``source`` names the file."""
    def step(self, n: int = 1) -> None:
        """Advance n steps of ``dt`` (releases the GIL; Ctrl-C raises KeyboardInterrupt between
        steps, leaving the state at a whole step). Raises SimulationError on blow-up."""
    def run(
        self,
        until: float | None = None,
        callback: Callable[[Simulation], object] | None = None,
        every: int = 1,
    ) -> int:
        """Step until time ``until`` (s, default the scene's end), calling ``callback(sim)`` every
        ``every`` steps; returns the steps taken."""
    def reset(self) -> None:
        """Back to the scene's initial state (parameters changed since are kept)."""
    def add_fibers(self, spec: Mapping[str, Any]) -> int:
        """Add the fibers of one ``[[fibers]]`` table (a dict) between steps; returns the fiber
        count. SceneError names a bad key inside the table."""
    def _add_fibers(self, spec: str) -> int: ...
    def coefficients(
        self,
        fiber: int,
        *,
        speed: float,
        diameter: float,
        span: float,
        stream: Sequence[float] = (1.0, 0.0, 0.0),
        axis: Sequence[float] = (0.0, 0.0, 1.0),
    ) -> tuple[float, float]:
        """``(C_D, C_L)`` of fiber ``fiber`` under the last step's force, as a cylinder of
        ``diameter`` and ``span`` (m) along ``axis`` in a stream of ``speed`` (m/s) along
        ``stream``: ``2 F·e / (ρ U² D span)``."""
    def _coefficients(
        self, fiber: int, stream: list[float], axis: list[float], size: list[float]
    ) -> list[float]: ...
    def remove_fiber(self, i: int) -> None:
        """Remove fiber ``i`` (particles, pins, drives); later fibers move down by one."""
    def checkpoint(self) -> bytes:
        """The full state, checksummed; ``restore`` + stepping gives bitwise-identical results."""
    def restore(self, data: bytes, source: str | None = None) -> None:
        """Load ``checkpoint()`` bytes of the same scene (ValueError if damaged or foreign)."""
    def diagnostics(self) -> dict[str, Any]:
        """max_divergence (1/s), kinetic_energy (J), momentum (kg·m/s ×3), cfl, substeps,
        pressure_iterations, pressure_residual, pressure_converged, viscosity_iterations,
        stage_ms (dict), step_ms, wall_ms_per_step, time, step."""
    def summary(self) -> dict[str, Any]: ...
    @property
    def time(self) -> float:
        """Simulated time (s), the shortest decimal of its float32 value (0.24, not 0.2399999946)."""
    @property
    def step_count(self) -> int: ...
    dt: float
    """Time step (s), settable: > 0 and representable in float32."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def end_time(self) -> float: ...
    @property
    def fps(self) -> float: ...
    @property
    def steps_per_frame(self) -> int: ...
    @property
    def frames(self) -> int: ...
    @property
    def output(self) -> dict[str, Any]: ...
    @property
    def scene(self) -> dict[str, Any]: ...
    @property
    def threads(self) -> int: ...
    @property
    def memory_bytes(self) -> int: ...
    @property
    def domain(self) -> dict[str, Any]:
        """``dict(size=(Lx, Ly, Lz) m, resolution=(nx, ny, nz), dx=m)``."""
    @property
    def boundaries(self) -> dict[str, dict[str, Any]]:
        """face name ("x_min".."z_max") → ``dict(type=..., ...)``."""
    @property
    def obstacles(self) -> list[dict[str, Any]]: ...
    @property
    def fluid(self) -> Fluid: ...
    @property
    def fibers(self) -> Fibers: ...
    @property
    def tracers(self) -> Tracers: ...
    viscosity: float
    """Kinematic viscosity (m²/s), ≥ 0."""
    pressure_tolerance: float
    """Relative residual of the pressure solve, in (0, 1)."""
    pressure_solver: str
    """"mgpcg" | "pcg" | "relaxation"."""
    @property
    def inflow_speed(self) -> float | None:
        """Largest inflow speed (m/s); None without an inflow face."""
    @inflow_speed.setter
    def inflow_speed(self, speed: float) -> None:
        """Scale every inflow face so the largest speed becomes ``speed`` (signs kept)."""
    @property
    def coupling_coefficient(self) -> float | None:
        """Drag coefficient c (kg/s per particle) of the first fiber (slender-body fibers: the
        equivalent normal drag per particle); setting it puts every fiber on the constant law."""
    @coupling_coefficient.setter
    def coupling_coefficient(self, c: float) -> None: ...
    @property
    def fiber_stiffness(self) -> float | None:
        """Bending stiffness EI (N·m²) of the fibers; setting it sets every fiber's."""
    @fiber_stiffness.setter
    def fiber_stiffness(self, ei: float) -> None: ...
    tracer_count: int
    """Number of tracers, 0 to 10 000 000; setting it reseeds them."""
