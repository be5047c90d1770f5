"""The VTK output opened the way its clients open it. With ParaView's pvpython (Debian
``paraview``, run under ``xvfb-run``): the ``.pvd`` loads as a multiblock whose blocks are named
fluid, fibers, tracers and obstacles, the fluid has point data, Stream Tracer and Contour run on
the whole multiblock (no Extract Block), the reader's time values are the frame times, and the
run's ParaView script builds tubes, a slice and streamlines from any working directory. Without
ParaView, the same structure is read with VTK's own XML readers (the PVD reader is ParaView's,
so the collection is read with pyvista's)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import record_hair_in_current

HERE = Path(__file__).resolve().parent
FRAMES = 3


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("vtkrun")
    sim, rec = record_hair_in_current(out, ["vtk"], FRAMES, tracers=300)
    return out, sim, [rec.times[i] for i in sorted(rec.times)]


@pytest.mark.skipif(shutil.which("pvpython") is None or shutil.which("xvfb-run") is None,
                    reason="ParaView (pvpython) and xvfb-run not installed (apt-get install paraview xvfb)")
def test_paraview_opens_the_run(run_dir) -> None:  # type: ignore[no-untyped-def]
    out, sim, times = run_dir
    inflow = float(sim.inflow_speed)
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", "pvpython", str(HERE / "pvpython_open_run.py"), str(out),
           "hair-in-current"]
    env = {"FF_CONTOUR": repr(0.9 * inflow), "PATH": "/usr/bin:/bin", "HOME": "/tmp"}
    for _ in range(2):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
        line = next((ln for ln in r.stdout.splitlines() if ln.startswith("FFJSON ")), None)
        # A virtual X server that is not ready aborts ParaView while it opens its render window,
        # before the script runs: that start-up is tried once more.
        if line is not None or "CreateAWindow" not in r.stderr:
            break
    assert line is not None, r.stdout[-2000:] + r.stderr[-2000:]
    d = json.loads(line[len("FFJSON "):])
    assert d["times"] == times == [0.0, 0.1, 0.2]
    blocks = d["blocks"]
    assert list(blocks) == ["fluid", "fibers", "tracers", "obstacles"]
    assert blocks["fluid"]["class"] == "vtkImageData"
    assert {"velocity", "velocity_magnitude", "pressure", "vorticity", "vorticity_magnitude"} <= \
        set(blocks["fluid"]["point_arrays"])
    assert blocks["fibers"]["point_arrays"] == ["fiber_in_contact", "fiber_tension", "fiber_velocity"]
    assert blocks["tracers"]["point_arrays"] == ["tracer_age", "tracer_speed", "tracer_velocity"]
    assert blocks["fluid"]["time"] == blocks["fibers"]["time"] == times[-1]
    assert blocks["obstacles"]["points"] > 0
    # Filters on the multiblock as loaded: streamlines inside the fluid, a non-empty contour.
    assert d["stream_points"] > 50
    fb, sb = blocks["fluid"]["bounds"], d["stream_bounds"]
    assert all(sb[2 * a] >= fb[2 * a] - 1e-6 and sb[2 * a + 1] <= fb[2 * a + 1] + 1e-6 for a in range(3))
    assert d["contour_points"] > 0
    # The run's script, run with the working directory elsewhere.
    assert {"fibers", "fiber tubes", "tracers", "obstacles", "fluid", "velocity slice", "streamlines"} <= \
        set(d["script_sources"])
    assert all(n > 0 for n in d["script_points"].values()), d["script_points"]


def test_vtk_readers_see_named_blocks_point_data_and_times(run_dir) -> None:  # type: ignore[no-untyped-def]
    import pyvista as pv
    from vtkmodules.vtkIOXML import vtkXMLGenericDataObjectReader

    out, sim, times = run_dir
    vtk_dir = out / "vtk"
    for i, t in enumerate(times):
        r = vtkXMLGenericDataObjectReader()
        r.SetFileName(str(vtk_dir / f"frame_{i:05d}.vtm"))
        r.Update()
        mb = r.GetOutput()
        names = [mb.GetMetaData(k).Get(mb.NAME()) for k in range(mb.GetNumberOfBlocks())]
        assert names == ["fluid", "fibers", "tracers", "obstacles"]
        fluid = mb.GetBlock(0)
        assert fluid.GetPointData().GetArray("velocity").GetNumberOfComponents() == 3
        assert fluid.GetCellData().GetNumberOfArrays() == 0
        for k in range(3):
            tv = mb.GetBlock(k).GetFieldData().GetArray("TimeValue")
            assert tv.GetDataType() == 11 and tv.GetValue(0) == t  # VTK_DOUBLE
    reader = pv.get_reader(str(vtk_dir / "hair-in-current.pvd"))
    assert reader.time_values == times
    reader.set_active_time_value(times[-1])
    mb = reader.read()[0]  # pyvista wraps each collection entry (here one .vtm) in a block of its own
    assert list(mb.keys()) == ["fluid", "fibers", "tracers", "obstacles"]
    fluid = pv.get_reader(str(vtk_dir / "fluid.pvd"))
    assert fluid.time_values == times
    # A Stream Tracer on the fluid as loaded (point data: no Cell Data to Point Data first).
    g = mb["fluid"]
    seeds = pv.PolyData(np.array([[0.02, 0.06, 0.06], [0.02, 0.03, 0.09]]))
    lines = g.streamlines_from_source(seeds, vectors="velocity", max_length=1.0)
    assert lines.n_points > 10
    assert g.contour([0.9 * float(sim.inflow_speed)], scalars="velocity_magnitude").n_points > 0
