"""Interrupting and resuming `fiberflow run`: a real SIGINT leaves a usable checkpoint, no partial
frame and a message saying how to resume (exit 130); `--resume` then finishes the run and every
frame is bitwise identical to an uninterrupted run's."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, assert_same_frames
from fiberflow.cli import main

SCENE = """\
[scene]
name = "resume-test"

[domain]
size = [0.12, 0.06, 0.06]
resolution = [16, 8, 8]

[boundaries]
x_min = { type = "inflow", speed = 0.05 }
x_max = { type = "outflow" }

[[fibers]]
type = "grid"
root_min = [0.04, 0.02, 0.0]
root_max = [0.06, 0.04, 0.0]
count = [2, 2]
direction = [0.0, 0.0, 1.0]
length = 0.03
particles = 8
[fibers.material]
bending_stiffness = 1e-8

[tracers]
count = 200

[time]
dt = 0.01
end = 0.6
fps = 20
"""
FRAMES = 13


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("ref")
    scene = d / "resume-test.toml"
    scene.write_text(SCENE)
    assert main(["run", str(scene), "--out", str(d / "full"), "--formats", "npz", "--quiet"]) == 0
    return scene, d / "full"


def test_resume_after_interrupt_mid_frame_is_bitwise_identical(reference, tmp_path: Path,  # type: ignore[no-untyped-def]
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    scene, full = reference
    out = tmp_path / "part"
    # Stop after 17 steps: between frames 3 and 4 (5 steps per frame).
    code = main(["run", str(scene), "--out", str(out), "--formats", "npz", "--quiet", "--stop-after-steps", "17"])
    assert code == 130
    err = capsys.readouterr().err
    assert "--resume" in err and str(out) in err
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "interrupted" and meta["frames_done"] == 3 and meta["step"] == 17
    assert len(list((out / "npz").glob("frame_*.npz"))) == 4
    assert main(["run", str(scene), "--out", str(out), "--resume", "--quiet"]) == 0
    assert_same_frames(full, out, FRAMES)
    assert json.loads((out / "run.json").read_text())["status"] == "complete"


def test_resume_refuses_a_changed_scene(reference, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    scene, _ = reference
    out = tmp_path / "part"
    assert main(["run", str(scene), "--out", str(out), "--formats", "npz", "--quiet", "--stop-after-steps", "4"]) == 130
    changed = tmp_path / "changed.toml"
    changed.write_text(SCENE.replace("speed = 0.05", "speed = 0.06"))
    capsys.readouterr()
    assert main(["run", str(changed), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "scene changed" in capsys.readouterr().err
    assert main(["run", str(scene), "--out", str(tmp_path / "nothing"), "--resume", "--quiet"]) == 2


# A slower variant for the real-signal test: 24×12×12 cells, 300 steps, 13 frames.
SCENE_SIG = (SCENE.replace("resolution = [16, 8, 8]", "resolution = [24, 12, 12]")
             .replace("end = 0.6", "end = 3.0").replace("fps = 20", "fps = 4"))


def test_sigint_leaves_a_usable_checkpoint_and_no_partial_frame(tmp_path: Path) -> None:
    scene = tmp_path / "resume-test.toml"
    scene.write_text(SCENE_SIG)
    out = tmp_path / "sig"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "fiberflow", "run", str(scene), "--out", str(out), "--formats", "npz",
                             "--threads", "1"], cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "npz" / "frame_00002.npz").exists():
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Resume with:" in stderr and "--resume" in stderr
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "interrupted" and meta["frames_done"] < 12
    # No partial frame: every frame file is complete (loads), no temporary files are left.
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]
    frames = sorted((out / "npz").glob("frame_*.npz"))
    assert len(frames) == meta["frames_done"] + 1
    for p in frames:
        with np.load(p) as z:
            assert z["u"].shape == (25, 12, 12)
    # The checkpoint is usable: it loads, and resuming completes the run bitwise like an
    # uninterrupted one.
    import fiberflow

    sim = fiberflow.Simulation.from_checkpoint((out / "checkpoint.bin").read_bytes())
    assert sim.step_count == meta["step"]
    r = subprocess.run([sys.executable, "-m", "fiberflow", "run", str(scene), "--out", str(out), "--resume", "--quiet"],
                       cwd=REPO, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert main(["run", str(scene), "--out", str(tmp_path / "full"), "--formats", "npz", "--quiet"]) == 0
    assert_same_frames(tmp_path / "full", out, FRAMES)
