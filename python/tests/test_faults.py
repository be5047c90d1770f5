"""Fault injection on `fiberflow run`, in real processes: a disk that fills up mid-run (a small
tmpfs), a read-only output folder and a read-only working directory (read-only mounts), and SIGINT
or SIGKILL at random moments from start-up to the final assembly. Each run either finishes, or stops
with one line naming the path and a run record saying ``failed``/``interrupted``; ``--resume`` then
gives frames bitwise identical to an uninterrupted run's, or is refused with one line saying how to
start again.

The mounts are made in a private user and mount namespace (``unshare``); where that is not allowed
the mount tests are skipped (the same failures are injected in-process in test_hardening.py).
``FIBERFLOW_FAULT_SEED`` picks other random moments for the signal test.
"""

from __future__ import annotations

import json
import os
import random
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, assert_same_frames, one_error_line
from fiberflow.runner import RunRecord

SCENE = """\
[scene]
name = "faults"

[domain]
size = [0.12, 0.06, 0.06]
resolution = [24, 12, 12]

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

[tracers]
count = 300

[time]
dt = 0.01
end = 0.3
fps = 50
"""
FRAMES = 16


def _env() -> dict[str, str]:
    env = dict(os.environ, PYVISTA_OFF_SCREEN="true")
    env.pop("PYTHONSTARTUP", None)
    return env


def _sh(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run ``args`` from the repository root; its exit code and output are for the caller to check."""
    return subprocess.run(args, check=False, cwd=REPO, env=_env(), capture_output=True, text=True, timeout=timeout)


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "fiberflow", *args]


def _can_mount() -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = _sh(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c",
                 "d=$(mktemp -d) && mount -t tmpfs -o size=1m tmpfs \"$d\""])
    return probe.returncode == 0


needs_mount = pytest.mark.skipif(not _can_mount(), reason="no private mount namespace (unshare) here")


def _in_namespace(script: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return _sh(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", script], timeout)


@pytest.fixture(scope="module")
def scene_and_reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, float]:
    d = tmp_path_factory.mktemp("faults")
    scene = d / "faults.toml"
    scene.write_text(SCENE)
    t0 = time.perf_counter()
    r = _sh(_cmd("run", str(scene), "--out", str(d / "ref"), "--formats", "npz,usd", "--quiet"))
    assert r.returncode == 0, r.stderr
    return scene, d / "ref", time.perf_counter() - t0


@needs_mount
def test_a_disk_that_fills_mid_run_fails_cleanly_and_resumes_once_there_is_room(
        scene_and_reference: tuple[Path, Path, float], tmp_path: Path) -> None:
    scene, ref, _ = scene_and_reference
    mnt, saved = tmp_path / "small-disk", tmp_path / "saved"
    mnt.mkdir()
    q = shlex.quote
    run = " ".join(q(a) for a in _cmd("run", str(scene), "--out", str(mnt / "run"), "--formats", "npz,vtk",
                                      "--quiet"))
    script = (
        f"mount -t tmpfs -o size=1m tmpfs {q(str(mnt))} || exit 99\n"
        f"{run} 2> {q(str(tmp_path / 'err1'))}; echo $? > {q(str(tmp_path / 'rc1'))}\n"
        f"cp {q(str(mnt / 'run' / 'run.json'))} {q(str(tmp_path / 'run1.json'))}\n"
        f"mount -o remount,size=200m {q(str(mnt))} || exit 98\n"
        f"{run} --resume 2> {q(str(tmp_path / 'err2'))}; echo $? > {q(str(tmp_path / 'rc2'))}\n"
        f"cp -a {q(str(mnt / 'run'))} {q(str(saved))}\n"
    )
    r = _in_namespace(script)
    assert r.returncode == 0, r.stderr
    err1 = (tmp_path / "err1").read_text()
    assert (tmp_path / "rc1").read_text().strip() == "1", err1
    line = one_error_line(err1)
    assert "No space left on device" in line and str(mnt / "run") in line, line
    assert "--resume" in err1
    assert json.loads((tmp_path / "run1.json").read_text())["status"] == "failed"
    assert (tmp_path / "rc2").read_text().strip() == "0", (tmp_path / "err2").read_text()
    assert_same_frames(ref, saved, FRAMES)
    assert not list(saved.rglob(".*.tmp*")), "no temporary file left behind"


@needs_mount
def test_read_only_output_folder_and_working_directory_are_one_line_errors(
        scene_and_reference: tuple[Path, Path, float], tmp_path: Path) -> None:
    scene, _, _ = scene_and_reference
    ro = tmp_path / "read-only"
    ro.mkdir()
    q = shlex.quote
    explicit = " ".join(q(a) for a in _cmd("run", str(scene), "--out", str(ro / "run"), "--quiet"))
    default = " ".join(q(a) for a in _cmd("run", str(scene), "--quiet"))
    script = (
        f"mount -t tmpfs -o ro tmpfs {q(str(ro))} || exit 99\n"
        f"{explicit} 2> {q(str(tmp_path / 'err1'))}; echo $? > {q(str(tmp_path / 'rc1'))}\n"
        f"cd {q(str(ro))} && PYTHONPATH={q(str(REPO / 'python'))} {default} 2> {q(str(tmp_path / 'err2'))};"
        f" echo $? > {q(str(tmp_path / 'rc2'))}\n"
    )
    r = _in_namespace(script)
    assert r.returncode == 0, r.stderr
    for n, where in (("1", str(ro / "run")), ("2", "runs/faults")):
        err = (tmp_path / f"err{n}").read_text()
        assert (tmp_path / f"rc{n}").read_text().strip() == "2", err
        line = one_error_line(err)
        assert "Read-only file system" in line and where in line and "--out" in line, line


def test_sigint_and_sigkill_at_random_moments_resume_bitwise_or_are_refused_clearly(
        scene_and_reference: tuple[Path, Path, float], tmp_path: Path) -> None:
    scene, ref, t_ref = scene_and_reference
    rng = random.Random(int(os.environ.get("FIBERFLOW_FAULT_SEED", "2024")))
    trials = [(sig, rng.uniform(0.0, 1.1 * t_ref)) for sig in (signal.SIGINT, signal.SIGKILL) * 3]
    outcomes = []
    for k, (sig, delay) in enumerate(trials):
        out = tmp_path / f"run{k}"
        cmd = _cmd("run", str(scene), "--out", str(out), "--formats", "npz,usd", "--quiet")
        proc = subprocess.Popen(cmd, cwd=REPO, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        if proc.poll() is None:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        what = f"{sig.name} after {delay:.2f} s (rc {proc.returncode})"
        if proc.returncode == 0:
            assert_same_frames(ref, out, FRAMES)
            outcomes.append("finished")
            continue
        if sig == signal.SIGINT:
            assert proc.returncode == 130 and "Traceback" not in err, (what, err)
            if (out / "run.json").exists():
                assert json.loads((out / "run.json").read_text())["status"] == "interrupted", what
        else:
            assert proc.returncode == -signal.SIGKILL, (what, err)
        r = _sh(_cmd("run", str(scene), "--out", str(out), "--resume", "--quiet"))
        if r.returncode == 0:
            assert_same_frames(ref, out, FRAMES)
            assert (out / "faults.usdc").is_file(), what
            outcomes.append("resumed")
            continue
        assert r.returncode == 2, (what, r.stderr)
        line = one_error_line(r.stderr)
        assert "nothing to resume" in line or "--overwrite" in line, (what, line)
        if (out / "run.json").exists():
            RunRecord.read(out)  # whatever was left is a valid record, so --overwrite can clear it
        again = _sh([*cmd, "--overwrite"])
        assert again.returncode == 0, (what, again.stderr)
        assert_same_frames(ref, out, FRAMES)
        outcomes.append("refused")
    assert outcomes.count("resumed") >= 1, outcomes


def test_ctrl_c_while_the_command_starts_exits_130_with_one_line() -> None:
    t0 = time.perf_counter()
    assert _sh([sys.executable, "-c", "import fiberflow.cli"]).returncode == 0
    t_import = time.perf_counter() - t0
    for frac in (0.5, 0.7, 0.9):
        proc = subprocess.Popen(_cmd("list"), cwd=REPO, env=_env(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        time.sleep(frac * t_import)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        what = f"SIGINT at {frac:.0%} of the start-up (rc {proc.returncode}): {err!r}"
        # 130, or killed by the SIGINT itself (-2, which a shell reports as 130) once Python re-raises it
        assert proc.returncode in (0, 130, -signal.SIGINT), what
        if proc.returncode != 0:
            assert "Traceback" not in err and "interrupted" in one_error_line(err), what
