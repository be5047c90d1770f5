"""``fiberflow run``: run a scene to the end, frame by frame, with a progress bar, exports,
checkpoints, Ctrl-C handling and ``--resume``.

Run directory layout::

    run.json          status, scene, frames, formats, the step reached (written atomically)
    scene.toml        a copy of the scene that was run
    checkpoint.bin    the full state (Simulation.checkpoint) after the last frame or at Ctrl-C
    vtk/ npz/ <name>.usdc preview.mp4 poster.png    the outputs (see fiberflow.export)

The checkpoint is rewritten after every frame and on Ctrl-C; frames are written atomically, so
an interrupted run never leaves a partial frame. ``--resume`` loads the checkpoint and carries on;
stepping is deterministic, so the result is bitwise the same as an uninterrupted run.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

from . import Simulation, SimulationError, resolve_scene
from ._io import write_bytes, write_json, write_text
from .export import Recorder, parse_formats

RUN_MARKER = "run.json"


class RunError(Exception):
    """A problem with the run directory or options (exit code 2)."""


@dataclass
class RunResult:
    status: str  # "complete" | "interrupted"
    out_dir: Path
    files: list[Path] = field(default_factory=list)
    frames_done: int = 0
    steps: int = 0
    seconds: float = 0.0


def scene_digest(sim: Simulation) -> str:
    return hashlib.sha256(json.dumps(sim.scene, sort_keys=True).encode()).hexdigest()


def _prepare_dir(out: Path, overwrite: bool, resume: bool) -> None:
    if resume:
        if not (out / RUN_MARKER).is_file() or not (out / "checkpoint.bin").is_file():
            raise RunError(f"{out}: nothing to resume (no {RUN_MARKER} and checkpoint.bin there)")
        return
    if out.exists():
        if not overwrite:
            raise RunError(f"{out}: run directory exists; pass --overwrite to replace it or --resume to continue it")
        if out.is_dir() and (out / RUN_MARKER).is_file():
            shutil.rmtree(out)
        elif out.is_dir() and not any(out.iterdir()):
            pass
        else:
            raise RunError(f"{out}: exists and is not a fiberflow run directory (no {RUN_MARKER}); not overwriting it")
    out.mkdir(parents=True, exist_ok=True)


class _Interrupt:
    """SIGINT/SIGTERM → a flag checked between steps (the step in progress finishes first)."""

    def __init__(self) -> None:
        self.hit = False
        self._old: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self.hit:  # a second Ctrl-C: give up at once
            raise KeyboardInterrupt
        self.hit = True

    def __enter__(self) -> _Interrupt:
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def run(scene: str, *, frames: int | None = None, out: str | None = None, formats: str | list[str] | None = None,
        threads: int | None = None, resume: bool = False, overwrite: bool = False, progress: bool = True,
        stream: TextIO = sys.stderr, stop_after_steps: int | None = None) -> RunResult:
    """Run ``scene`` (a gallery name or path). Raises SceneError for bad scenes, RunError for bad
    options or run directories (both before anything is written), SimulationError on blow-up.
    ``stop_after_steps`` simulates a Ctrl-C after that many steps (for tests)."""
    path = resolve_scene(scene)
    text = path.read_text(encoding="utf-8")
    sim = Simulation.from_toml(text, str(path), threads=threads)  # SceneError before any output
    fmt = parse_formats(formats) if formats is not None else list(sim.output["formats"])
    if frames is not None and frames < 1:
        raise RunError(f"--frames must be ≥ 1 (got {frames})")
    out_dir = Path(out) if out else Path(sim.output["dir"] or Path("runs") / sim.name)
    digest = scene_digest(sim)

    meta: dict[str, Any]
    if resume:
        _prepare_dir(out_dir, overwrite, resume)
        meta = json.loads((out_dir / RUN_MARKER).read_text())
        if meta.get("scene_digest") != digest:
            raise RunError(f"{out_dir}: the scene changed since this run started; resume needs the same scene")
        if formats is not None and fmt != meta["formats"]:
            raise RunError(f"{out_dir}: --formats differs from the run's ({','.join(meta['formats'])})")
        if frames is not None and frames != meta["frames"]:
            raise RunError(f"{out_dir}: --frames differs from the run's ({meta['frames']})")
        fmt = meta["formats"]
        n_frames = int(meta["frames"])
        sim = Simulation.from_checkpoint((out_dir / "checkpoint.bin").read_bytes(), threads=threads)
    else:
        _prepare_dir(out_dir, overwrite, resume)
        n_frames = frames if frames is not None else int(sim.frames)
        meta = {
            "fiberflow": _version(),
            "scene": sim.name,
            "scene_source": str(path),
            "scene_digest": digest,
            "formats": fmt,
            "frames": n_frames,
            "steps_per_frame": int(sim.steps_per_frame),
            "dt": float(sim.dt),
            "status": "running",
            "frames_done": 0,
            "step": 0,
        }
        write_text(out_dir / "scene.toml", text)
        write_json(out_dir / RUN_MARKER, meta)

    spf = int(meta["steps_per_frame"])
    total_steps = (n_frames - 1) * spf
    recorder = Recorder(sim, out_dir, fmt)
    if not resume:
        recorder.capture(0)
        write_bytes(out_dir / "checkpoint.bin", sim.checkpoint())
    start_step = int(sim.step_count)
    bar = _progress(total_steps, start_step, progress, stream, sim.name)
    t0 = time.perf_counter()
    status = "complete"
    steps_this_run = 0
    try:
        with _Interrupt() as intr:
            while sim.step_count < total_steps:
                sim.step(1)
                steps_this_run += 1
                k = int(sim.step_count)
                if k % spf == 0:
                    recorder.capture(k // spf)
                    write_bytes(out_dir / "checkpoint.bin", sim.checkpoint())
                    meta.update(frames_done=k // spf, step=k)
                    write_json(out_dir / RUN_MARKER, meta)
                if bar is not None:
                    _update(bar, sim)
                if stop_after_steps is not None and steps_this_run >= stop_after_steps:
                    intr.hit = True
                if intr.hit and sim.step_count < total_steps:
                    status = "interrupted"
                    break
    except SimulationError:
        meta.update(status="failed")
        write_json(out_dir / RUN_MARKER, meta)
        raise
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t0
    if status == "interrupted":
        write_bytes(out_dir / "checkpoint.bin", sim.checkpoint())
        meta.update(status="interrupted", step=int(sim.step_count))
        write_json(out_dir / RUN_MARKER, meta)
        return RunResult("interrupted", out_dir, recorder.files(), int(meta["frames_done"]), steps_this_run, elapsed)
    files = recorder.close()
    meta.update(status="complete", frames_done=n_frames - 1, step=int(sim.step_count), seconds=elapsed)
    write_json(out_dir / RUN_MARKER, meta)
    manifest = out_dir / "files.txt"
    write_text(manifest, "".join(f"{p.relative_to(out_dir)}\n" for p in files))
    return RunResult("complete", out_dir, files, n_frames - 1, steps_this_run, elapsed)


def _version() -> str:
    from . import __version__

    return str(__version__)


def _progress(total: int, initial: int, enabled: bool, stream: TextIO, name: str):  # type: ignore[no-untyped-def]
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", desc=name, file=stream, dynamic_ncols=True,
                mininterval=0.5 if stream.isatty() else 5.0, smoothing=0.1)


def _update(bar: Any, sim: Simulation) -> None:
    d = sim.diagnostics()
    bar.set_postfix_str(f"t={sim.time:.3f}s p_it={d['pressure_iterations']} div={d['max_divergence']:.1e}", refresh=False)
    bar.update(1)


def describe_outputs(out_dir: Path, files: list[Path], scene_name: str) -> str:
    """The end-of-run summary: every file written, and how to open each kind."""
    lines = [f"Wrote {len(files)} files to {out_dir}/:"]
    for p in files:
        lines.append(f"  {p.relative_to(out_dir)}  ({_size(p)})")
    names = {p.name for p in files}
    lines.append("Open them with:")
    if f"{scene_name}.pvd" in names:
        lines.append(f"  ParaView:        paraview {out_dir / 'vtk' / (scene_name + '.pvd')}   (press play)")
    if f"{scene_name}.usdc" in names:
        lines.append(f"  Houdini/Blender/Omniverse/usdview:  {out_dir / (scene_name + '.usdc')}  (File > Import > USD)")
    if "preview.mp4" in names:
        lines.append(f"  Video:           {out_dir / 'preview.mp4'}   poster: {out_dir / 'poster.png'}")
    if any(p.parent.name == "npz" for p in files):
        lines.append(f"  NumPy:           np.load('{out_dir / 'npz' / 'frame_00000.npz'}')")
    lines.append(f"  (list: {out_dir / 'files.txt'})")
    return "\n".join(lines)


def _size(p: Path) -> str:
    n = p.stat().st_size
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024  # type: ignore[assignment]
    return f"{n} B"


def resume_hint(scene: str, out_dir: Path) -> str:
    return f"fiberflow run {scene} --out {out_dir} --resume"


__all__ = ["RunError", "RunResult", "describe_outputs", "resume_hint", "run", "scene_digest"]

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
