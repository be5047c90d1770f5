"""Analysis views added to the extension's classes in Python, over arrays the core computes.

``Fluid``: the cell-centred velocity, vorticity vector, divergence and Q-criterion (computed in
the core from the velocity gradient at cell centres). ``Fibers``: ``len(sim.fibers)`` and
``sim.fibers[i]``, a :class:`Fiber` reading one fiber's slice of the contiguous arrays.
``Simulation.add_fibers(spec)``: one ``[[fibers]]`` table (a dict), built and checked by the core
as in a scene file, added between steps. ``Simulation.coefficients(fiber, ...)``: a body's drag
and lift coefficients, computed by the core from the force on the fiber.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._core import Fibers, Fluid, Simulation

_F32 = npt.NDArray[np.float32]


def _cell_velocity(self: Fluid) -> _F32:
    """Face velocities averaged to cell centres (m/s), float32 (nx, ny, nz, 3)."""
    return self.cell_field("velocity")


def _vorticity(self: Fluid) -> _F32:
    """Vorticity ω = ∇×u (1/s) at cell centres, float32 (nx, ny, nz, 3)."""
    return self.cell_field("vorticity")


def _divergence(self: Fluid) -> _F32:
    """Discrete divergence ∇·u (1/s) per cell (the one the projection drives to 0), (nx, ny, nz)."""
    return self.cell_field("divergence")[..., 0]


def _q_criterion(self: Fluid) -> _F32:
    """Q = ½(‖Ω‖² − ‖S‖²) (1/s²) per cell, (nx, ny, nz); Q > 0 marks vortex cores."""
    return self.cell_field("q_criterion")[..., 0]


class Fiber:
    """One fiber of a simulation: copies of its slice of ``sim.fibers``' arrays, read on access."""

    def __init__(self, fibers: Fibers, index: int) -> None:
        self._fibers = fibers
        self.index = index

    def _slice(self) -> slice:
        o = self._fibers.offsets
        return slice(int(o[self.index]), int(o[self.index + 1]))

    @property
    def positions(self) -> _F32:
        """Particle positions (m), float32 (n, 3), base to tip."""
        return self._fibers.positions[self._slice()]

    @property
    def velocities(self) -> _F32:
        """Particle velocities (m/s), float32 (n, 3)."""
        return self._fibers.velocities[self._slice()]

    @property
    def tension(self) -> _F32:
        """Stretch-spring tension (N) per particle, float32 (n,)."""
        return self._fibers.tension[self._slice()]

    @property
    def tip(self) -> _F32:
        """Position (m) of the last particle, float32 (3,)."""
        return self.positions[-1]

    @property
    def length(self) -> float:
        """Current arc length (m): the sum of the segment lengths."""
        p = self.positions.astype(np.float64)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    @property
    def radius(self) -> float:
        """Radius (m)."""
        return float(self._fibers.radii[self.index])

    def __repr__(self) -> str:
        return f"Fiber({self.index}, particles={self._slice().stop - self._slice().start})"


def _len(self: Fibers) -> int:
    return int(self.count)


def _getitem(self: Fibers, i: int) -> Fiber:
    n = int(self.count)
    j = i + n if i < 0 else i
    if not 0 <= j < n:
        raise IndexError(f"fiber index {i} out of range ({n} fibers)")
    return Fiber(self, j)


def _iter(self: Fibers) -> Iterator[Fiber]:
    return (Fiber(self, i) for i in range(int(self.count)))


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):  # NumPy scalars and arrays
        return obj.tolist()
    raise TypeError(f"add_fibers: {type(obj).__name__} is not a scene value")


def _add_fibers(self: Simulation, spec: Mapping[str, Any]) -> int:
    """Add the fibers of one ``[[fibers]]`` table (a dict with the TOML keys, e.g.
    ``{"type": "strand", "start": [...], "direction": [...], "length": 0.04, "particles": 9}``),
    checked against this scene's domain and obstacles; returns the new fiber count. The fluid is
    untouched; ``reset()`` returns to the scene's fibers. Raises SceneError naming the bad key."""
    return int(self._add_fibers(json.dumps(dict(spec), default=_json_default)))


def _coefficients(
    self: Simulation,
    fiber: int,
    *,
    speed: float,
    diameter: float,
    span: float,
    stream: Sequence[float] = (1.0, 0.0, 0.0),
    axis: Sequence[float] = (0.0, 0.0, 1.0),
) -> tuple[float, float]:
    """Drag and lift coefficients ``(C_D, C_L)`` of fiber ``fiber`` (a ring, say) under the last
    step's force ``F = diagnostics()["fiber_force"][fiber]``, as a cylinder of ``diameter`` and
    ``span`` (m) along ``axis`` in a uniform stream of ``speed`` (m/s) along ``stream``:
    ``C_D = 2 F·e_U / (ρ U² D span)``, ``C_L`` the same along ``axis × stream`` (ρ the fluid's
    density). Raises ValueError for a bad body or before the first step."""
    size = [float(speed), float(diameter), float(span)]
    cd, cl = self._coefficients(int(fiber), [float(x) for x in stream], [float(x) for x in axis], size)
    return float(cd), float(cl)


for _cls, _name, _fn in [
    (Fluid, "cell_velocity", _cell_velocity),
    (Fluid, "vorticity", _vorticity),
    (Fluid, "divergence", _divergence),
    (Fluid, "q_criterion", _q_criterion),
    (Fibers, "__len__", _len),
    (Fibers, "__getitem__", _getitem),
    (Fibers, "__iter__", _iter),
    (Simulation, "add_fibers", _add_fibers),
    (Simulation, "coefficients", _coefficients),
]:
    setattr(_cls, _name, _fn)
