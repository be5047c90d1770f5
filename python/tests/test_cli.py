"""The command line: `run` writes every format and a summary naming each file, refuses to
overwrite a run directory without --overwrite, and `list`, `check`, `info`, `schema` and `view`
behave as documented (exit codes 0/2)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, scene_dict, shrink
from fiberflow.cli import main


def _small_scene(tmp_path: Path, name: str = "hair-in-current") -> Path:
    import tomllib  # noqa: F401  (scene_dict uses it)

    s = shrink(scene_dict(name), factor=4, tracers=200)
    p = tmp_path / f"{name}.toml"
    p.write_text(_to_toml(s))
    return p


def _to_toml(d: dict, prefix: str = "") -> str:  # type: ignore[type-arg]
    """A small TOML writer for the scene dicts of the tests (tables, arrays of tables, inline values)."""
    lines: list[str] = []
    tables: list[tuple[str, dict]] = []  # type: ignore[type-arg]
    arrays: list[tuple[str, list]] = []  # type: ignore[type-arg]
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v) and k in ("fibers", "obstacles"):
            arrays.append((k, v))
        else:
            lines.append(f"{k} = {_val(v)}")
    out = "\n".join(lines) + "\n"
    for k, v in tables:
        out += f"\n[{prefix}{k}]\n" + _to_toml(v, f"{prefix}{k}.")
    for k, items in arrays:
        for it in items:
            out += f"\n[[{prefix}{k}]]\n" + _to_toml(it, f"{prefix}{k}.")
    return out


def _val(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_val(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def test_run_writes_all_formats_and_names_every_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = _small_scene(tmp_path)
    out = tmp_path / "run"
    assert main(["run", str(scene), "--frames", "3", "--out", str(out), "--quiet", "--threads", "2"]) == 0
    text = capsys.readouterr().out
    files = (out / "files.txt").read_text().split()
    for f in ["vtk/hair-in-current.pvd", "vtk/fluid_00002.vti", "vtk/fibers_00000.vtp", "vtk/tracers_00001.vtp",
              "npz/frame_00002.npz", "hair-in-current.usdc", "preview.mp4", "poster.png"]:
        assert f in files
    for f in files:
        assert (out / f).is_file()
    # A grouped summary (count and size per format, what to open), the full list in files.txt.
    assert f"Wrote {len(files)} files" in text and str(out / "files.txt") in text
    assert re.search(r"ParaView \(vtk/\) +\d+ files", text) and re.search(r"NumPy \(npz/\) +3 files", text)
    assert len(text.splitlines()) < 20 < len(files)
    assert "paraview" in text and "preview.mp4" in text
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["frames"] == 3
    assert not list(out.rglob(".*.tmp*")), "no temporary files left"
    # An existing run directory is never replaced without --overwrite.
    stamp = (out / "run.json").stat().st_mtime_ns
    assert main(["run", str(scene), "--frames", "2", "--out", str(out), "--quiet"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "run.json").stat().st_mtime_ns == stamp and (out / "preview.mp4").exists()
    assert main(["run", str(scene), "--frames", "2", "--out", str(out), "--quiet", "--overwrite", "--formats", "npz"]) == 0
    assert not (out / "preview.mp4").exists() and (out / "npz" / "frame_00001.npz").exists()


def test_overwrite_refuses_a_directory_that_is_not_a_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = _small_scene(tmp_path)
    other = tmp_path / "precious"
    other.mkdir()
    (other / "thesis.tex").write_text("keep me")
    assert main(["run", str(scene), "--out", str(other), "--overwrite", "--quiet"]) == 2
    assert "not a fiberflow run directory" in capsys.readouterr().err
    assert (other / "thesis.tex").read_text() == "keep me"


def test_bad_format_is_a_usage_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = _small_scene(tmp_path)
    assert main(["run", str(scene), "--out", str(tmp_path / "r"), "--formats", "vtk,gif"]) == 2
    assert "gif" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_list_check_info_schema(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    gallery = ["original-box", "hair-in-current", "hair-brush", "rope-drag", "rope-coil", "kelp-bed"]
    for n in [*gallery, "flapping-filament", "cavity"]:
        assert n in out
    assert "INVALID" not in out
    assert main(["check", "cavity"]) == 0
    assert "ok" in capsys.readouterr().out
    assert main(["info", "original-box", "--steps", "2", "--warmup", "1"]) == 0
    out = capsys.readouterr().out
    assert "ms/step" in out and "16×16×16" in out and "B/cell" in out
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "Scene"
    assert {"domain", "time", "fibers", "boundaries"} <= set(schema["properties"])


def test_info_gives_each_fiber_reynolds_number_and_warns_on_slender_body_above_one() -> None:
    from fiberflow.cli import _reynolds_lines

    hair = scene_dict("hair-in-current")
    # U·2a/ν = 0.05 m/s · 0.5 mm / 1e-6 m²/s = 25.
    (line,) = _reynolds_lines(hair)
    assert "Re_d = 25 " in line and "cylinder" in line and "warning" not in line
    hair["fibers"][0]["material"]["drag_law"] = "slender_body"
    assert "warning" in _reynolds_lines(hair)[0]


def test_view_is_registered() -> None:
    # `fiberflow view --help` works whether or not the viewer module is present.
    r = subprocess.run([sys.executable, "-m", "fiberflow", "view", "--help"], capture_output=True, text=True,
                       cwd=REPO, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "usage: fiberflow view" in r.stdout


def test_console_script_entry_point_runs() -> None:
    exe = Path(sys.executable).with_name("fiberflow")
    r = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("fiberflow ")


FAST_INFLOW = """[domain]
size = [0.08, 0.08, 0.08]
resolution = [8, 8, 8]
[boundaries]
x_min = { type = "inflow", speed = 1.0 }
x_max = { type = "outflow" }
[time]
dt = 0.05
end = 0.2
fps = 10
[output]
formats = ["npz"]
"""


def test_a_run_above_cfl_1_warns_once_and_substepping_silences_it(tmp_path: Path) -> None:
    import io

    from fiberflow.runner import run

    # 1 m/s through cells of 1 cm with dt = 0.05 s: CFL 5
    for max_cfl, warnings in [(0.0, 1), (1.0, 0)]:
        scene = tmp_path / f"inflow{max_cfl}.toml"
        scene.write_text(FAST_INFLOW + f"[solver]\nmax_cfl = {max_cfl}\n")
        err = io.StringIO()
        run(str(scene), out=str(tmp_path / f"run{max_cfl}"), progress=False, stream=err)
        lines = [x for x in err.getvalue().splitlines() if "CFL" in x]
        assert len(lines) == warnings, err.getvalue()
        if warnings:
            cfl = float(re.search(r"CFL (\d+\.\d+) > 1", lines[0]).group(1))  # type: ignore[union-attr]
            assert cfl > 1.0 and "solver.max_cfl = 1" in lines[0]


def test_info_says_why_the_pressure_solve_stopped(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "cavity", "--steps", "2", "--warmup", "1"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "last step" in x)
    assert re.search(r"pressure \d+ it \((converged: residual \S+ ≤ 1e-05|stopped at the float32 round-off "
                     r"floor: residual \S+|not converged: residual \S+ at the iteration cap)\)", line), line
