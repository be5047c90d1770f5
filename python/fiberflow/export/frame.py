"""One output frame: a snapshot of everything the exporters write, taken from a Simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

F32 = npt.NDArray[np.float32]


@dataclass
class Frame:
    """A snapshot. Lagrangian arrays are always present; fluid arrays only when ``fluid``."""

    index: int
    time: float
    step: int
    dx: float
    size: tuple[float, float, float]
    resolution: tuple[int, int, int]
    fiber_positions: F32
    fiber_velocities: F32
    fiber_offsets: npt.NDArray[np.int64]
    fiber_tension: F32
    fiber_radii: F32
    tracer_positions: F32
    tracer_speeds: F32
    u: F32 | None = None
    v: F32 | None = None
    w: F32 | None = None
    pressure: F32 | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def capture(cls, sim: Any, index: int, fluid: bool = True) -> Frame:
        d = sim.domain
        fl = sim.fluid
        fb = sim.fibers
        tr = sim.tracers
        f = cls(
            index=index,
            time=float(sim.time),
            step=int(sim.step_count),
            dx=float(d["dx"]),
            size=tuple(float(x) for x in d["size"]),  # type: ignore[arg-type]
            resolution=tuple(int(x) for x in d["resolution"]),  # type: ignore[arg-type]
            fiber_positions=fb.positions,
            fiber_velocities=fb.velocities,
            fiber_offsets=fb.offsets,
            fiber_tension=fb.tension,
            fiber_radii=fb.radii,
            tracer_positions=tr.positions,
            tracer_speeds=tr.speeds,
        )
        if fluid:
            f.u, f.v, f.w, f.pressure = fl.u, fl.v, fl.w, fl.pressure
        return f

    # ---- derived fluid fields (cell centred, C order [i, j, k]) ----

    def cell_velocity(self) -> F32:
        """Face velocities averaged to cell centres, (nx, ny, nz, 3)."""
        assert self.u is not None and self.v is not None and self.w is not None
        cu = 0.5 * (self.u[1:, :, :] + self.u[:-1, :, :])
        cv = 0.5 * (self.v[:, 1:, :] + self.v[:, :-1, :])
        cw = 0.5 * (self.w[:, :, 1:] + self.w[:, :, :-1])
        return np.stack([cu, cv, cw], axis=-1).astype(np.float32)

    def vorticity_magnitude(self, cell_velocity: F32 | None = None) -> F32:
        """|∇×u| (1/s) at cell centres from central differences of the cell velocity."""
        c = self.cell_velocity() if cell_velocity is None else cell_velocity
        h = self.dx

        def d(comp: int, axis: int) -> npt.NDArray[np.float64]:
            if c.shape[axis] < 2:
                return np.zeros(c.shape[:3])
            return np.gradient(c[..., comp].astype(np.float64), h, axis=axis)

        wx = d(2, 1) - d(1, 2)
        wy = d(0, 2) - d(2, 0)
        wz = d(1, 0) - d(0, 1)
        return np.sqrt(wx * wx + wy * wy + wz * wz).astype(np.float32)

    # ---- cache (Lagrangian data + time), used to assemble USD and MP4 at the end ----

    def lagrangian_arrays(self) -> dict[str, Any]:
        return {
            "index": np.int64(self.index),
            "time": np.float64(self.time),
            "step": np.int64(self.step),
            "dx": np.float64(self.dx),
            "size": np.asarray(self.size, dtype=np.float64),
            "resolution": np.asarray(self.resolution, dtype=np.int64),
            "fiber_positions": self.fiber_positions,
            "fiber_velocities": self.fiber_velocities,
            "fiber_offsets": self.fiber_offsets,
            "fiber_tension": self.fiber_tension,
            "fiber_radii": self.fiber_radii,
            "tracer_positions": self.tracer_positions,
            "tracer_speeds": self.tracer_speeds,
        }

    def all_arrays(self) -> dict[str, Any]:
        a = self.lagrangian_arrays()
        if self.u is not None:
            a.update(u=self.u, v=self.v, w=self.w, pressure=self.pressure)
        return a

    @classmethod
    def load(cls, path: Path) -> Frame:
        with np.load(path) as z:
            f = cls(
                index=int(z["index"]),
                time=float(z["time"]),
                step=int(z["step"]),
                dx=float(z["dx"]),
                size=tuple(float(x) for x in z["size"]),  # type: ignore[arg-type]
                resolution=tuple(int(x) for x in z["resolution"]),  # type: ignore[arg-type]
                fiber_positions=z["fiber_positions"],
                fiber_velocities=z["fiber_velocities"],
                fiber_offsets=z["fiber_offsets"],
                fiber_tension=z["fiber_tension"],
                fiber_radii=z["fiber_radii"],
                tracer_positions=z["tracer_positions"],
                tracer_speeds=z["tracer_speeds"],
            )
            if "u" in z:
                f.u, f.v, f.w, f.pressure = z["u"], z["v"], z["w"], z["pressure"]
        return f
