"""Shared helpers for the Python tests: gallery scenes as dicts, shrunk for speed."""

from __future__ import annotations

import copy
import os
import signal
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

# A shell that starts the tests in the background (`make test &`, nohup) leaves SIGINT ignored, and
# Python then keeps it ignored: the Ctrl-C tests here and in the viewer's child processes would
# test nothing. Ctrl-C raises KeyboardInterrupt again (and children start with the default).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

import fiberflow  # noqa: E402
from fiberflow.export import Recorder  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO / "scenes"


# The smallest valid TOML scene: an 8³ box stepped to 0.05 s (tests append tables to it).
MINIMAL_TOML = """\
[domain]
size = [0.08, 0.08, 0.08]
resolution = [8, 8, 8]

[time]
dt = 0.01
end = 0.05
"""


def scene_dict(name: str) -> dict[str, Any]:
    """A gallery scene as a dict (the TOML structure)."""
    with open(SCENES / f"{name}.toml", "rb") as f:
        return tomllib.load(f)


def shrink(scene: dict[str, Any], factor: int = 2, tracers: int | None = 500) -> dict[str, Any]:
    """The same scene on a grid `factor` times coarser (dx scaled), with fewer tracers."""
    s = copy.deepcopy(scene)
    dom = s["domain"]
    if "resolution" in dom:
        dom["resolution"] = [max(4, n // factor) for n in dom["resolution"]]
        dom.pop("dx", None)
    if tracers is not None and "tracers" in s:
        s["tracers"]["count"] = tracers
    return s


def tiny_box(**over: Any) -> dict[str, Any]:
    """A closed 8³ box of water for quick API tests; `over` replaces whole top-level tables."""
    s: dict[str, Any] = {
        "domain": {"size": [0.08, 0.08, 0.08], "resolution": [8, 8, 8]},
        "time": {"dt": 0.01, "end": 0.1},
    }
    s.update(over)
    return s


def record_hair_in_current(out: Path, formats: list[str], frames: int, tracers: int) -> tuple[fiberflow.Simulation, Recorder]:
    """The hair-in-current scene on a grid 3 times coarser with `tracers` tracers, recorded in
    `formats` to `out`: `frames` frames one scene frame apart, the first at t = 0; the recorder is
    closed (its outputs assembled)."""
    sim = fiberflow.Simulation(shrink(scene_dict("hair-in-current"), factor=3, tracers=tracers))
    rec = Recorder(sim, out, formats)
    rec.capture()
    for _ in range(frames - 1):
        sim.step(sim.steps_per_frame)
        rec.capture()
    rec.close()
    return sim, rec


def run_frames(run_dir: Path) -> dict[str, dict[str, np.ndarray]]:
    """Every NPZ frame of a run directory: file name → array name → array."""
    out = {}
    for p in sorted((run_dir / "npz").glob("frame_*.npz")):
        with np.load(p) as z:
            out[p.name] = {k: z[k] for k in z.files}
    return out


def assert_same_frames(a: Path, b: Path, count: int) -> None:
    """Runs `a` and `b` wrote the same `count` NPZ frames, bitwise."""
    fa, fb = run_frames(a), run_frames(b)
    assert sorted(fa) == sorted(fb) and len(fa) == count, (sorted(fa), sorted(fb))
    for name in fa:
        for k in fa[name]:
            assert np.array_equal(fa[name][k], fb[name][k]), (name, k)


def one_error_line(err: str) -> str:
    """The one line of `err` that fiberflow wrote (asserting there is exactly one, and no traceback)."""
    lines = [ln for ln in err.splitlines() if ln.startswith("fiberflow")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def toml_scene(tmp_path: Path):  # type: ignore[no-untyped-def]
    """Write TOML text to a file and return its path."""

    def make(text: str, name: str = "bad.toml") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p

    return make


__all__ = ["REPO", "SCENES", "assert_same_frames", "fiberflow", "one_error_line", "record_hair_in_current", "run_frames",
           "scene_dict", "shrink", "tiny_box"]
