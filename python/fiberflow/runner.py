"""``fiberflow run``: run a scene to the end, frame by frame, with a progress bar, exports,
checkpoints, Ctrl-C handling and ``--resume``.

Run directory layout::

    run.json          the run record: status, scene, frames, formats, the step reached, and the
                      files this run may write (written atomically)
    scene.toml        a copy of the scene that was run
    checkpoint.bin    the full state (Simulation.checkpoint) after the last frame or at Ctrl-C
    vtk/ npz/ <name>.usdc preview.mp4 poster.png    the outputs (see fiberflow.export)
    files.txt         the outputs written, one a line (at the end)

``<name>`` is the scene name as a safe file name (``fiberflow._io.path_slug``). The checkpoint is
rewritten after every frame and on Ctrl-C; frames are written atomically, so an interrupted run
never leaves a partial frame. ``--resume`` loads the checkpoint and carries on; stepping is
deterministic, so the result is bitwise the same as an uninterrupted run.

A run that stops early says so in ``run.json``: ``interrupted`` (Ctrl-C or SIGTERM, at any point
from start-up to the final assembly of the USD stage and the video) or ``failed`` (an I/O error such
as a full disk, or a blow-up). ``--overwrite`` removes only what a valid run record lists; anything
else in the directory stays.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import shlex
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from types import FrameType
from typing import Any, TextIO

from . import SceneError, Simulation, SimulationError, resolve_scene
from ._io import bad_name_reason, os_error_message, path_slug, read_scene_text, write_bytes, write_json, write_text
from .export import FORMATS, Recorder, parse_formats

RUN_MARKER = "run.json"
CHECKPOINT = "checkpoint.bin"
#: Frame indices are written with five digits (``frame_00042.npz``).
MAX_FRAMES = 100_000
#: Worker threads a run may ask for (the extension refuses more).
MAX_THREADS = 256
STATUSES = ("running", "interrupted", "failed", "complete")
_FRAME_FIELD = "{:05d}"


class RunError(Exception):
    """A problem with the run directory or options (exit code 2); nothing was written."""


class RunFailed(Exception):
    """The run stopped on an I/O error (exit code 1); ``run.json`` says ``failed``. ``resumable``:
    a checkpoint is there, so ``--resume`` can carry on once the cause is fixed."""

    def __init__(self, message: str, out_dir: Path, resumable: bool) -> None:
        super().__init__(message)
        self.out_dir = out_dir
        self.resumable = resumable


@dataclass
class RunResult:
    status: str  # "complete" | "interrupted"
    out_dir: Path
    files: list[Path] = field(default_factory=list)
    frames_done: int = 0
    steps: int = 0
    seconds: float = 0.0
    name: str = ""  # the scene name as used in file names
    resumable: bool = True


def scene_digest(sim: Simulation) -> str:
    return hashlib.sha256(json.dumps(sim.scene, sort_keys=True).encode()).hexdigest()


# ---- the run record and the files it owns ----

def planned_files(name: str, formats: list[str]) -> tuple[list[str], list[str]]:
    """Every file a run of ``formats`` may write, relative to its directory: the single files, and
    the per-frame series as patterns with one ``{:05d}`` for the frame index (see fiberflow.export)."""
    fixed = [RUN_MARKER, "scene.toml", CHECKPOINT, "files.txt"]
    series = ["npz/frame_{:05d}.npz" if "npz" in formats else ".frames/frame_{:05d}.npz"]
    if "vtk" in formats:
        from .export.vtk import SERIES, fixed_files

        series += list(SERIES.values())
        fixed += fixed_files(name)
    if "usd" in formats:
        fixed += [f"{name}.usdc", f"{name}_blender.py"]
    if "mp4" in formats:
        fixed += ["preview.mp4", "poster.png"]
    return fixed, series


def _safe_relative(p: object) -> bool:
    if not isinstance(p, str) or not p or "\\" in p or "\0" in p:
        return False
    pp = PurePosixPath(p)
    return not pp.is_absolute() and len(pp.parts) <= 2 and all(part not in ("", ".", "..") for part in pp.parts)


# The temporary sibling `_io.atomic_path` writes before renaming: ".<stem>.<random>.tmp<suffix>".
_TMP = re.compile(r"^\.(?P<stem>.+)\.[A-Za-z0-9_]+\.tmp(?P<suffix>\.[^.]*)?$")


def _series_pattern(series: str) -> re.Pattern[str]:
    head, tail = series.split(_FRAME_FIELD)
    return re.compile(re.escape(head) + r"(\d{5,})" + re.escape(tail))


@dataclass
class RunRecord:
    """A valid ``run.json``: its fields, and which files of the directory belong to the run."""

    meta: dict[str, Any]
    fixed: frozenset[str]
    series: list[re.Pattern[str]]
    frames: int

    @classmethod
    def read(cls, out_dir: Path) -> RunRecord:
        """Parse ``out_dir/run.json``; RunError (one line, naming it) unless it is a fiberflow run record."""
        path = out_dir / RUN_MARKER
        try:
            meta = json.loads(path.read_bytes().decode("utf-8"))
        except OSError as e:
            raise RunError(f"{os_error_message(e, path)}") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise RunError(f"{path}: not a fiberflow run record ({type(e).__name__}: {str(e).splitlines()[0]})") from None
        why = cls._invalid(meta)
        if why:
            raise RunError(f"{path}: not a fiberflow run record ({why})")
        if "files" in meta:
            fixed, series = list(meta["files"]), list(meta["frame_files"])
        else:  # written before run records listed their files: the layout follows from the formats
            fixed, series = planned_files(meta["scene"], meta["formats"])
        return cls(meta, frozenset(fixed), [_series_pattern(s) for s in series], int(meta["frames"]))

    @staticmethod
    def _invalid(meta: object) -> str | None:
        if not isinstance(meta, dict):
            return "not a JSON object"
        for key, kind in (("fiberflow", str), ("scene", str), ("status", str), ("scene_digest", str),
                          ("formats", list), ("frames", int), ("steps_per_frame", int)):
            if not isinstance(meta.get(key), kind) or isinstance(meta.get(key), bool):
                return f"no {key!r} of type {kind.__name__}"
        if meta["status"] not in STATUSES:
            return f"unknown status {meta['status']!r}"
        if not re.fullmatch(r"[0-9a-f]{64}", meta["scene_digest"]):
            return "scene_digest is not a SHA-256 digest"
        if not 1 <= meta["frames"] <= MAX_FRAMES or meta["steps_per_frame"] < 1:
            return "frames or steps_per_frame out of range"
        if any(f not in FORMATS for f in meta["formats"]):
            return "unknown output format"
        if "files" in meta:
            files, series = meta.get("files"), meta.get("frame_files")
            if not isinstance(files, list) or not isinstance(series, list):
                return "files and frame_files must be lists"
            if not all(_safe_relative(f) for f in files + series):
                return "a listed file is not a plain path inside the run directory"
            if not all(isinstance(s, str) and s.count(_FRAME_FIELD) == 1 for s in series):
                return f"a frame file pattern without one {_FRAME_FIELD}"
        else:
            if not _safe_relative(meta["scene"]) or path_slug(meta["scene"]) != meta["scene"]:
                return "no file list, and the scene name is not a plain file name"
        return None

    @classmethod
    def planned(cls, fixed: list[str], series: list[str]) -> RunRecord:
        """The files a new run may write, frames of any index included."""
        return cls({}, frozenset(fixed), [_series_pattern(s) for s in series], MAX_FRAMES)

    def owns(self, rel: str) -> bool:
        """Whether the file at ``rel`` (relative, ``/``-separated) is one the run wrote (or a
        temporary it left when killed mid-write)."""
        if rel in self.fixed:
            return True
        for pat in self.series:
            m = pat.fullmatch(rel)
            if m and int(m.group(1)) < self.frames:
                return True
        parent, _, base = rel.rpartition("/")
        m = _TMP.match(base)
        if m:
            target = (parent + "/" if parent else "") + m.group("stem") + (m.group("suffix") or "")
            return target != rel and self.owns(target)
        return False


def _clear_run(out: Path, record: RunRecord) -> None:
    """Remove the files ``record`` owns (run.json last), then the folders left empty."""
    marker = out / RUN_MARKER
    for dirpath, _dirnames, filenames in os.walk(out, followlinks=False):
        d = Path(dirpath)
        for fn in filenames:
            p = d / fn
            if p != marker and record.owns(p.relative_to(out).as_posix()):
                p.unlink()
    marker.unlink(missing_ok=True)
    for sub in (".frames", "npz", "vtk"):
        try:
            (out / sub).rmdir()
        except OSError:
            pass  # absent, or holding files that are not the run's


def _in_the_way(out: Path, old: RunRecord, new: RunRecord) -> str | None:
    """A file that the old run does not own but the new one could write (or read back as one of
    its frames), relative to ``out``; None when there is none."""
    for dirpath, _dirnames, filenames in os.walk(out, followlinks=False):
        for fn in filenames:
            rel = (Path(dirpath) / fn).relative_to(out).as_posix()
            if not old.owns(rel) and new.owns(rel):
                return rel
    return None


def _prepare_dir(out: Path, overwrite: bool, plan: RunRecord) -> None:
    """A fresh run directory: refuse an existing one unless ``overwrite`` and it is a fiberflow run
    whose removal leaves nothing in the new run's way."""
    try:
        if out.is_symlink() or (out.exists() and not out.is_dir()):
            raise RunError(f"{out}: exists and is not a directory; not overwriting it")
        if out.is_dir() and any(out.iterdir()):
            if not overwrite:
                raise RunError(f"{out}: run directory exists; pass --overwrite to replace it or --resume to continue it")
            if not (out / RUN_MARKER).is_file():
                raise RunError(f"{out}: exists and is not a fiberflow run directory (no {RUN_MARKER}); not overwriting it")
            old = RunRecord.read(out)
            clash = _in_the_way(out, old, plan)
            if clash is not None:
                raise RunError(f"{out / clash}: not a file of the run being replaced, and in the new run's way; "
                               "move it elsewhere (nothing was removed)")
            _clear_run(out, old)
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"cannot use {out} as the run directory: {os_error_message(e, out)} "
                       "(pass --out DIR to write elsewhere)") from None


def _mark(out_dir: Path, meta: dict[str, Any], **update: Any) -> None:
    """Update and write the run record, best effort: on a full disk the atomic write cannot make
    its temporary copy, so the record is then rewritten in place (it is small and only shrinks or
    grows by a few bytes). Other errors leave the old record."""
    meta.update(update)
    target = out_dir / RUN_MARKER
    try:
        write_json(target, meta)
    except OSError as e:
        if e.errno != errno.ENOSPC:
            return
        try:
            with open(target, "w", encoding="utf-8") as f:
                f.write(json.dumps(meta, sort_keys=True) + "\n")
        except OSError:
            pass


class _Interrupt:
    """SIGINT/SIGTERM for the whole run. While ``soft`` (between steps), the first signal only sets
    ``hit`` (the step in progress finishes, then the run stops at a consistent state); otherwise, and
    on a second signal, it raises KeyboardInterrupt at once (every file is written atomically, so
    nothing is left half-written)."""

    def __init__(self) -> None:
        self.hit = False
        self.soft = False
        self._old: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self.hit or not self.soft:
            raise KeyboardInterrupt
        self.hit = True

    def __enter__(self) -> _Interrupt:
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def run(scene: str, *, frames: int | None = None, out: str | None = None, formats: str | list[str] | None = None,
        threads: int | None = None, resume: bool = False, overwrite: bool = False, progress: bool = True,
        stream: TextIO = sys.stderr, stop_after_steps: int | None = None) -> RunResult:
    """Run ``scene`` (a gallery name or path). Raises SceneError for bad scenes and RunError for bad
    options or run directories (both before anything is written), RunFailed on an I/O error during
    the run, SimulationError on blow-up (both after marking ``run.json`` failed). Ctrl-C returns a
    result with status ``interrupted``. ``stop_after_steps`` simulates a Ctrl-C after that many steps
    (for tests)."""
    with _Interrupt() as intr:
        return _run(intr, scene, frames=frames, out=out, formats=formats, threads=threads, resume=resume,
                    overwrite=overwrite, progress=progress, stream=stream, stop_after_steps=stop_after_steps)


def _run(intr: _Interrupt, scene: str, *, frames: int | None, out: str | None, formats: str | list[str] | None,
         threads: int | None, resume: bool, overwrite: bool, progress: bool, stream: TextIO,
         stop_after_steps: int | None) -> RunResult:
    if threads is not None and not 0 <= threads <= MAX_THREADS:
        raise RunError(f"--threads must be between 1 and {MAX_THREADS} (got {threads})")
    if frames is not None and not 1 <= frames <= MAX_FRAMES:
        raise RunError(f"--frames must be between 1 and {MAX_FRAMES} (got {frames})")
    path = resolve_scene(scene)
    text = read_scene_text(path)
    sim = Simulation.from_toml(text, str(path), threads=threads)  # SceneError before any output
    why = bad_name_reason(sim.name)
    if why:
        raise SceneError(f"{path}: scene.name {why}; give [scene] name = \"...\" a printable name")
    name = path_slug(sim.name)
    if formats is not None:
        try:
            fmt = parse_formats(formats)
        except ValueError as e:
            spec = formats if isinstance(formats, str) else ",".join(formats)
            raise RunError(f"--formats {spec!r}: {e}") from None
    else:
        fmt = parse_formats(sim.output["formats"], allow_empty=True)
    out_dir = Path(out) if out else Path(sim.output["dir"] or Path("runs") / name)
    digest = scene_digest(sim)

    if resume:
        if not (out_dir / RUN_MARKER).is_file():
            raise RunError(f"{out_dir}: nothing to resume (no {RUN_MARKER} there)")
        meta = RunRecord.read(out_dir).meta
        if not (out_dir / CHECKPOINT).is_file():
            raise RunError(f"{out_dir}: nothing to resume (the run stopped before its first checkpoint); "
                           "start it again with --overwrite")
        if meta["scene_digest"] != digest:
            raise RunError(f"{out_dir}: the scene changed since this run started; resume needs the same scene")
        if formats is not None and fmt != meta["formats"]:
            raise RunError(f"{out_dir}: --formats differs from the run's ({','.join(meta['formats'])})")
        if frames is not None and frames != meta["frames"]:
            raise RunError(f"{out_dir}: --frames differs from the run's ({meta['frames']})")
        fmt = list(meta["formats"])
        n_frames = int(meta["frames"])
        if meta.get("files") is None:
            fixed, series = planned_files(str(meta["scene"]), fmt)
            meta.update(files=fixed, frame_files=series)
        name = str(meta.get("name", meta["scene"]))
        try:
            data = (out_dir / CHECKPOINT).read_bytes()
        except OSError as e:
            raise RunError(f"cannot resume: {os_error_message(e, out_dir / CHECKPOINT)}") from None
        try:
            sim = Simulation.from_checkpoint(data, threads=threads)
        except (ValueError, RuntimeError) as e:
            raise RunError(f"{out_dir / CHECKPOINT}: cannot resume from it: {str(e).splitlines()[0]}; "
                           "start the run again with --overwrite") from None
        if int(sim.step_count) > (n_frames - 1) * int(meta["steps_per_frame"]):
            raise RunError(f"{out_dir / CHECKPOINT}: its step {sim.step_count} is past the run's end; "
                           "start the run again with --overwrite")
    else:
        n_frames = frames if frames is not None else int(sim.frames)
        if not 1 <= n_frames <= MAX_FRAMES:
            raise RunError(f"{path}: the scene has {n_frames} frames; a run writes at most {MAX_FRAMES} "
                           "(pass --frames N)")
        fixed, series = planned_files(name, fmt)
        _prepare_dir(out_dir, overwrite, RunRecord.planned(fixed, series))
        meta = {
            "fiberflow": _version(),
            "scene": sim.name,
            "name": name,
            "scene_source": str(path),
            "scene_digest": digest,
            "formats": fmt,
            "frames": n_frames,
            "steps_per_frame": int(sim.steps_per_frame),
            "dt": float(sim.dt),
            "status": "running",
            "frames_done": 0,
            "step": 0,
            "files": fixed,
            "frame_files": series,
        }

    spf = int(meta["steps_per_frame"])
    total_steps = (n_frames - 1) * spf
    has_checkpoint = resume
    bar = None
    steps_this_run = 0
    t0 = time.perf_counter()
    try:
        if not resume:
            write_json(out_dir / RUN_MARKER, meta)
            write_text(out_dir / "scene.toml", text)
            write_bytes(out_dir / CHECKPOINT, sim.checkpoint())
            has_checkpoint = True
        else:
            _mark(out_dir, meta, status="running")
        k = int(sim.step_count)
        bar = _progress(total_steps, k, progress, stream, sim.name)
        recorder = Recorder(sim, out_dir, fmt, name=name)
        if k % spf == 0 and k // spf not in recorder.times:  # stopped before this frame was written
            recorder.capture(k // spf)
        intr.soft = True
        substeps = float(sim.scene.get("solver", {}).get("max_cfl", 0.0)) > 0.0
        while sim.step_count < total_steps:
            sim.step(1)
            steps_this_run += 1
            if not substeps and (warning := cfl_warning(sim)):
                (bar.write if bar is not None else print)(f"fiberflow: warning: {warning}", file=stream)
                substeps = True  # said once
            k = int(sim.step_count)
            if k % spf == 0:
                recorder.capture(k // spf)
                write_bytes(out_dir / CHECKPOINT, sim.checkpoint())
                _mark(out_dir, meta, frames_done=k // spf, step=k)
            if bar is not None:
                _update(bar, sim)
            if stop_after_steps is not None and steps_this_run >= stop_after_steps:
                intr.hit = True
            if intr.hit and sim.step_count < total_steps:
                break
        intr.soft = False
        if bar is not None:
            bar.close()
            bar = None
        if intr.hit and sim.step_count < total_steps:
            write_bytes(out_dir / CHECKPOINT, sim.checkpoint())
            _mark(out_dir, meta, status="interrupted", step=int(sim.step_count))
            return RunResult("interrupted", out_dir, recorder.files(), int(meta["frames_done"]), steps_this_run,
                             time.perf_counter() - t0, name)
        files = recorder.close(_phase_bars(progress, stream))
        elapsed = time.perf_counter() - t0
        write_text(out_dir / "files.txt", "".join(f"{p.relative_to(out_dir).as_posix()}\n" for p in files))
        _mark(out_dir, meta, status="complete", frames_done=n_frames - 1, step=int(sim.step_count), seconds=elapsed)
        return RunResult("complete", out_dir, files, n_frames - 1, steps_this_run, elapsed, name)
    except KeyboardInterrupt:
        intr.soft = False
        _mark(out_dir, meta, status="interrupted")
        return RunResult("interrupted", out_dir, [], int(meta["frames_done"]), steps_this_run,
                         time.perf_counter() - t0, name, resumable=has_checkpoint)
    except OSError as e:
        _mark(out_dir, meta, status="failed", error=os_error_message(e))
        raise RunFailed(os_error_message(e), out_dir, has_checkpoint) from None
    except SimulationError as e:
        _mark(out_dir, meta, status="failed", error=str(e).splitlines()[0] if str(e) else "simulation error")
        raise
    finally:
        intr.soft = False
        if bar is not None:
            bar.close()


def cfl_warning(sim: Simulation) -> str | None:
    """The warning for a step that moved the flow more than one cell (CFL > 1) without substeps.

    Semi-Lagrangian advection stays stable there but loses accuracy; ``solver.max_cfl = 1``
    splits such steps into substeps instead."""
    cfl = float(sim.diagnostics()["cfl"])
    if not cfl > 1.0:
        return None
    return (f"CFL {cfl:.2f} > 1 at t = {sim.time:g} s: the flow crosses more than one cell per step; "
            "lower time.dt or set solver.max_cfl = 1 to substep")


def _version() -> str:
    from . import __version__

    return str(__version__)


def _progress(total: int, initial: int, enabled: bool, stream: TextIO, name: str):  # type: ignore[no-untyped-def]
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", desc=name, file=stream, dynamic_ncols=True,
                mininterval=0.5 if stream.isatty() else 5.0, smoothing=0.1)


def _phase_bars(enabled: bool, stream: TextIO):  # type: ignore[no-untyped-def]
    """The Recorder's ``progress``: one bar per export phase after stepping (None when quiet)."""
    if not enabled:
        return None
    from tqdm import tqdm

    def bar(phase: str, total: int):  # type: ignore[no-untyped-def]
        return tqdm(total=total, desc=f"  {phase}", unit="frame" if total > 1 else "file", file=stream,
                    dynamic_ncols=True, mininterval=0.5 if stream.isatty() else 5.0, leave=True)

    return bar


def _update(bar: Any, sim: Simulation) -> None:
    d = sim.diagnostics()
    bar.set_postfix_str(f"t={sim.time:.3f}s p_it={d['pressure_iterations']} div={d['max_divergence']:.1e}", refresh=False)
    bar.update(1)


#: How each kind of output is grouped in the summary: (label, test on the path relative to the run).
_GROUPS: list[tuple[str, Callable[[PurePosixPath], bool]]] = [
    ("ParaView (vtk/)", lambda p: p.parts[0] == "vtk" or p.name.endswith("_paraview.py")),
    ("USD", lambda p: p.suffix == ".usdc" or p.name.endswith("_blender.py")),
    ("preview", lambda p: p.name in ("preview.mp4", "poster.png")),
    ("NumPy (npz/)", lambda p: p.parts[0] == "npz"),
]


def describe_outputs(out_dir: Path, files: list[Path], scene_name: str) -> str:
    """The end-of-run summary: per format, how many files and how large, then the files to open
    and how; the full list is in ``files.txt`` (``scene_name`` is the name used in file names,
    ``RunResult.name``)."""
    rels = [(p, PurePosixPath(p.relative_to(out_dir).as_posix())) for p in files]
    total = sum(_bytes(p) for p in files)
    lines = [f"Wrote {len(files)} {'file' if len(files) == 1 else 'files'} ({_human(total)}) to {out_dir}/:"]
    rest = list(rels)
    for label, test in _GROUPS:
        mine = [p for p, r in rest if test(r)]
        rest = [(p, r) for p, r in rest if not test(r)]
        if mine:
            lines.append(f"  {label:<16} {len(mine):>6} {'file ' if len(mine) == 1 else 'files'}  "
                         f"{_human(sum(_bytes(p) for p in mine)):>10}")
    if rest:
        lines.append(f"  {'other':<16} {len(rest):>6} files  {_human(sum(_bytes(p) for p, _ in rest)):>10}")
    names = {r.as_posix() for _, r in rels}
    lines.append("Open:")
    if f"vtk/{scene_name}.pvd" in names:
        lines.append(f"  ParaView   paraview {out_dir / 'vtk' / (scene_name + '.pvd')}   (press play; blocks fluid, "
                     "fibers, tracers, obstacles)")
        if f"{scene_name}_paraview.py" in names:
            lines.append(f"             pvpython {out_dir / (scene_name + '_paraview.py')}   (or File > Load State: "
                         "tubes, slice, streamlines)")
    if f"{scene_name}.usdc" in names:
        lines.append(f"  USD        {out_dir / (scene_name + '.usdc')}   (Houdini, Omniverse, usdview; File > Import > "
                     "USD)")
        if f"{scene_name}_blender.py" in names:
            lines.append(f"  Blender    blender --python {out_dir / (scene_name + '_blender.py')}   (imports at the "
                         "scene's frame rate)")
    if "preview.mp4" in names:
        lines.append(f"  Video      {out_dir / 'preview.mp4'}   poster: {out_dir / 'poster.png'}")
    if any(r.parts[0] == "npz" for _, r in rels):
        lines.append(f"  NumPy      np.load('{out_dir / 'npz' / 'frame_00000.npz'}')")
    lines.append(f"Every file: {out_dir / 'files.txt'}")
    return "\n".join(lines)


def _bytes(p: Path) -> int:
    try:
        return p.stat().st_size
    except OSError:
        return 0


def _human(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n} B"


def resume_hint(scene: str, out_dir: Path) -> str:
    return f"fiberflow run {shlex.quote(scene)} --out {shlex.quote(str(out_dir))} --resume"


__all__ = ["MAX_FRAMES", "MAX_THREADS", "RunError", "RunFailed", "RunRecord", "RunResult", "describe_outputs",
           "planned_files", "resume_hint", "run", "scene_digest"]
