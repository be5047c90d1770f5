"""The USD stage as Houdini and Blender read it (usd-core): timeCodesPerSecond and
framesPerSecond equal the scene's fps and the start/end time codes span the frames (so playback
runs at the scene's rate), the domain box is a guide (never rendered), every visible prim is
bound to a UsdPreviewSurface material, fibers have a colour, tracers a per-point displayColor that
follows their speed, obstacle meshes are kept; and the Blender script sets Blender's frame rate
to the stage's."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import record_hair_in_current
from fiberflow.export.usd import blender_fps, viridis

FRAMES = 4


@pytest.fixture(scope="module")
def stage_run(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    from pxr import Usd

    out = tmp_path_factory.mktemp("usd")
    sim, _ = record_hair_in_current(out, ["usd"], FRAMES, tracers=200)
    return out, sim, Usd.Stage.Open(str(out / "hair-in-current.usdc"))


def test_stage_plays_at_the_scene_rate(stage_run) -> None:  # type: ignore[no-untyped-def]
    out, sim, stage = stage_run
    assert stage.GetTimeCodesPerSecond() == stage.GetFramesPerSecond() == sim.fps == 10
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, FRAMES - 1)
    # One time code per frame: the seconds of the last sample are the run's last frame time.
    assert stage.GetEndTimeCode() / stage.GetTimeCodesPerSecond() == pytest.approx(0.3)
    layer = stage.GetRootLayer()
    assert layer.HasTimeCodesPerSecond() and layer.HasFramesPerSecond()


def test_domain_is_a_guide_and_prims_have_preview_materials(stage_run) -> None:  # type: ignore[no-untyped-def]
    from pxr import UsdGeom, UsdShade

    out, sim, stage = stage_run
    assert UsdGeom.Imageable(stage.GetPrimAtPath("/World/Domain")).ComputePurpose() == UsdGeom.Tokens.guide
    for path in ("/World/Fibers", "/World/Tracers", "/World/Obstacles/Obstacle_0"):
        prim = stage.GetPrimAtPath(path)
        assert UsdGeom.Imageable(prim).ComputePurpose() == UsdGeom.Tokens.default_
        mat, _rel = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        assert mat, path
        shader = mat.ComputeSurfaceSource()[0]
        assert shader.GetIdAttr().Get() == "UsdPreviewSurface"
    fiber_mat = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/World/Fibers")).ComputeBoundMaterial()[0]
    color = fiber_mat.ComputeSurfaceSource()[0].GetInput("diffuseColor").Get()
    assert color[0] > color[1] > color[2]  # orange
    tracer_mat = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/World/Tracers")).ComputeBoundMaterial()[0]
    src = tracer_mat.ComputeSurfaceSource()[0].GetInput("diffuseColor").GetConnectedSources()[0][0]
    reader = UsdShade.Shader(src.source.GetPrim())
    assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float3"
    assert reader.GetInput("varname").Get() == "displayColor"
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Obstacles/Obstacle_0"))
    assert len(mesh.GetPointsAttr().Get()) > 8 and len(sim.obstacles) == 1


def test_tracer_colours_follow_speed(stage_run) -> None:  # type: ignore[no-untyped-def]
    from pxr import UsdGeom

    out, sim, stage = stage_run
    pts = UsdGeom.Points(stage.GetPrimAtPath("/World/Tracers"))
    pv = UsdGeom.PrimvarsAPI(pts.GetPrim())
    col = pts.GetDisplayColorPrimvar()
    assert col.GetInterpolation() == UsdGeom.Tokens.vertex
    assert col.GetAttr().GetNumTimeSamples() == FRAMES
    t = FRAMES - 1
    speed = np.array(pv.GetPrimvar("speed").Get(t))
    c = np.array(col.Get(t))
    assert c.shape == (len(speed), 3)
    # The colour scale ends at the largest per-frame 99th percentile of the speeds.
    smax = max(float(np.percentile(np.array(pv.GetPrimvar("speed").Get(k)), 99)) for k in range(FRAMES))
    assert np.allclose(c, viridis(speed / smax), atol=1e-6)
    order = np.argsort(speed)
    assert (np.diff(c[order, 1]) >= -1e-7).all()  # faster is brighter (viridis green rises throughout)
    # viridis runs from dark purple (slow) to yellow (fast).
    assert viridis(np.array([0.0]))[0] == pytest.approx([0.267, 0.005, 0.329])
    assert viridis(np.array([1.0]))[0] == pytest.approx([0.993, 0.906, 0.144])


def test_blender_script_sets_the_stage_rate(stage_run) -> None:  # type: ignore[no-untyped-def]
    out, sim, stage = stage_run
    text = (out / "hair-in-current_blender.py").read_text()
    assert "scene.render.fps = 10\n" in text and "scene.render.fps_base = 1.0\n" in text
    assert "'hair-in-current.usdc'" in text and str(out) not in text
    compile(text, "blender.py", "exec")
    for fps in (10.0, 24.0, 12.5, 29.97):
        n, base = blender_fps(fps)
        assert isinstance(n, int) and n / base == pytest.approx(fps, rel=1e-12)
