"""VTK output for ParaView (written with pyvista).

Per frame, in ``vtk/``:
- ``fluid_NNNNN.vti``: ImageData of the grid (origin 0, spacing dx), cell data ``velocity``
  (m/s, faces averaged to cell centres), ``pressure`` (Pa) and ``vorticity`` (|∇×u|, 1/s);
- ``fibers_NNNNN.vtp``: PolyData, one polyline per fiber, point data ``velocity`` (m/s),
  ``tension`` (N) and ``fiber_id``;
- ``tracers_NNNNN.vtp``: PolyData points (one vertex each), point data ``speed`` (m/s).

``<name>.pvd`` is a collection of all three series over time: open it in ParaView and press play.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .._io import atomic_path, write_text
from .frame import Frame

SERIES = ("fluid", "fibers", "tracers")


def _vtk_order(a: np.ndarray) -> np.ndarray:
    """(nx, ny, nz[, c]) C-order [i, j, k] → VTK's flat order (i fastest)."""
    if a.ndim == 4:
        return np.ascontiguousarray(a.transpose(2, 1, 0, 3)).reshape(-1, a.shape[3])
    return np.ascontiguousarray(a.transpose(2, 1, 0)).reshape(-1)


def fluid_mesh(frame: Frame):  # type: ignore[no-untyped-def]
    import pyvista as pv

    nx, ny, nz = frame.resolution
    grid = pv.ImageData(dimensions=(nx + 1, ny + 1, nz + 1), spacing=(frame.dx,) * 3, origin=(0.0, 0.0, 0.0))
    cv = frame.cell_velocity()
    grid.cell_data["velocity"] = _vtk_order(cv)
    assert frame.pressure is not None
    grid.cell_data["pressure"] = _vtk_order(frame.pressure.astype(np.float32))
    grid.cell_data["vorticity"] = _vtk_order(frame.vorticity_magnitude(cv))
    grid.cell_data.active_vectors_name = "velocity"
    return grid


def fibers_mesh(frame: Frame):  # type: ignore[no-untyped-def]
    import pyvista as pv

    pts = np.asarray(frame.fiber_positions, dtype=np.float32).reshape(-1, 3)
    off = np.asarray(frame.fiber_offsets, dtype=np.int64)
    lines: list[int] = []
    fid = np.zeros(len(pts), dtype=np.int32)
    for f in range(len(off) - 1):
        a, b = int(off[f]), int(off[f + 1])
        lines.append(b - a)
        lines.extend(range(a, b))
        fid[a:b] = f
    mesh = pv.PolyData(pts) if len(pts) else pv.PolyData()
    if lines:
        mesh.lines = np.asarray(lines, dtype=np.int64)
    if len(pts):
        mesh.point_data["velocity"] = np.asarray(frame.fiber_velocities, dtype=np.float32).reshape(-1, 3)
        mesh.point_data["tension"] = np.asarray(frame.fiber_tension, dtype=np.float32)
        mesh.point_data["fiber_id"] = fid
    return mesh


def tracers_mesh(frame: Frame):  # type: ignore[no-untyped-def]
    import pyvista as pv

    pts = np.asarray(frame.tracer_positions, dtype=np.float32).reshape(-1, 3)
    if len(pts) == 0:
        return pv.PolyData()
    mesh = pv.PolyData(pts)  # pyvista adds one vertex cell per point
    mesh.point_data["speed"] = np.asarray(frame.tracer_speeds, dtype=np.float32)
    return mesh


class VtkWriter:
    """Writes the per-frame files; ``close`` writes the .pvd over every frame on disk."""

    def __init__(self, out_dir: Path, name: str, fluid: bool = True) -> None:
        self.dir = out_dir / "vtk"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.fluid = fluid

    def _save(self, mesh, path: Path) -> None:  # type: ignore[no-untyped-def]
        with atomic_path(path) as tmp:
            mesh.save(str(tmp), binary=True)

    def write(self, frame: Frame) -> list[Path]:
        out = []
        i = frame.index
        if self.fluid and frame.pressure is not None:
            p = self.dir / f"fluid_{i:05d}.vti"
            self._save(fluid_mesh(frame), p)
            out.append(p)
        p = self.dir / f"fibers_{i:05d}.vtp"
        self._save(fibers_mesh(frame), p)
        out.append(p)
        p = self.dir / f"tracers_{i:05d}.vtp"
        self._save(tracers_mesh(frame), p)
        out.append(p)
        return out

    def close(self, times: dict[int, float]) -> list[Path]:
        """Write ``<name>.pvd`` listing every series file of the frames in ``times`` (index → s)."""
        rows = []
        for i in sorted(times):
            for part, series in enumerate(SERIES):
                ext = "vti" if series == "fluid" else "vtp"
                f = self.dir / f"{series}_{i:05d}.{ext}"
                if f.is_file():
                    rows.append(
                        f"    <DataSet timestep={quoteattr(repr(times[i]))} group={quoteattr(series)} "
                        f'part="{part}" file={quoteattr(f.name)}/>'
                    )
        text = (
            '<?xml version="1.0"?>\n'
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            "  <Collection>\n" + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n"
        )
        pvd = self.dir / f"{self.name}.pvd"
        write_text(pvd, text)
        return [pvd]
