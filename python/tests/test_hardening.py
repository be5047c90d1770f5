"""Bad input and failing I/O at the command line: every problem is one line naming what is wrong
and where, exit 2 for bad input (nothing written) or 1 for a failure during a run (``run.json``
says ``failed`` and the message says how to resume), 130 for Ctrl-C at any point (``run.json``
says ``interrupted``); no run ever overwrites or deletes a file that is not its own."""

from __future__ import annotations

import errno
import json
import shutil
import time
from pathlib import Path
from typing import Any

import fiberflow
import pytest
from conftest import assert_same_frames, one_error_line, tiny_box
from fiberflow import runner
from fiberflow.cli import main
from fiberflow.runner import RunRecord

HERE = Path(__file__).resolve().parent
SCENES = HERE / "scenes"
SMALL = SCENES / "small.toml"  # 6 frames, one step each


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("ref") / "run"
    assert main(["run", str(SMALL), "--out", str(d), "--formats", "npz", "--quiet"]) == 0
    return d


# ---- I/O failures ----

def test_disk_full_during_a_run_marks_it_failed_and_resume_finishes_it_bitwise(
        reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    real = runner.write_bytes
    calls = {"n": 0}

    def full_on_third_checkpoint(target: Any, data: bytes) -> Path:
        if Path(target).name == "checkpoint.bin":
            calls["n"] += 1
            if calls["n"] == 3:
                raise OSError(errno.ENOSPC, "No space left on device", str(target))
        return real(target, data)

    monkeypatch.setattr(runner, "write_bytes", full_on_third_checkpoint)
    assert main(["run", str(SMALL), "--out", str(out), "--formats", "npz", "--quiet"]) == 1
    err = capsys.readouterr().err
    line = one_error_line(err)
    assert "No space left on device" in line and str(out / "checkpoint.bin") in line
    assert "--resume" in err
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "failed" and "No space left" in meta["error"]
    monkeypatch.setattr(runner, "write_bytes", real)
    assert main(["run", str(SMALL), "--out", str(out), "--resume", "--quiet"]) == 0
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert_same_frames(reference, out, 6)


def test_an_unusable_output_path_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert main(["run", str(SMALL), "--out", str(blocker / "run"), "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert str(blocker) in line and "--out" in line
    assert blocker.read_text() == "not a folder"


def test_schema_to_an_unwritable_path_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    assert main(["schema", "--out", str(blocker / "schema.json")]) == 2
    assert str(blocker) in one_error_line(capsys.readouterr().err)


# ---- --overwrite ----

def test_overwrite_refuses_a_run_json_that_is_not_a_run_record(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "d"
    d.mkdir()
    (d / "run.json").write_text("{}\n")
    (d / "data.csv").write_text("1\n")
    assert main(["run", str(SMALL), "--frames", "2", "--out", str(d), "--overwrite", "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "not a fiberflow run record" in line and str(d / "run.json") in line
    assert (d / "data.csv").read_text() == "1\n" and (d / "run.json").read_text() == "{}\n"


def test_overwrite_refuses_a_record_that_lists_files_outside_its_folder(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "d"
    assert main(["run", str(SMALL), "--frames", "2", "--out", str(d), "--formats", "npz", "--quiet"]) == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("mine")
    meta = json.loads((d / "run.json").read_text())
    meta["files"].append("../victim.txt")
    (d / "run.json").write_text(json.dumps(meta))
    assert main(["run", str(SMALL), "--frames", "2", "--out", str(d), "--overwrite", "--quiet"]) == 2
    assert "not a plain path inside the run directory" in one_error_line(capsys.readouterr().err)
    assert victim.read_text() == "mine" and (d / "npz" / "frame_00001.npz").is_file()


def test_overwrite_removes_only_the_files_the_run_record_lists(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "d"
    assert main(["run", str(SMALL), "--frames", "4", "--out", str(d), "--formats", "npz,vtk", "--quiet"]) == 0
    (d / "notes.txt").write_text("keep")
    (d / "vtk" / "my-filter.py").write_text("keep")
    stray = d / "npz" / "frame_00009.npz"  # not the run's (frame 9 of 4), but where a new run's frames go
    stray.write_text("someone else's")
    new_run = ["run", str(SMALL), "--frames", "2", "--out", str(d), "--formats", "npz", "--overwrite", "--quiet"]
    assert main(new_run) == 2
    assert str(stray) in one_error_line(capsys.readouterr().err)
    assert stray.read_text() == "someone else's" and (d / "vtk" / "fluid_00003.vti").is_file()  # nothing removed
    stray.unlink()
    assert main(new_run) == 0
    assert (d / "notes.txt").read_text() == "keep" and (d / "vtk" / "my-filter.py").read_text() == "keep"
    assert sorted(p.name for p in (d / "npz").glob("frame_0000*.npz")) == ["frame_00000.npz", "frame_00001.npz"]
    assert not list((d / "vtk").glob("*.vt?")), "the old run's VTK frames are gone"


def test_every_file_a_run_writes_is_listed_in_its_record(tmp_path: Path) -> None:
    d = tmp_path / "d"
    assert main(["run", str(SMALL), "--frames", "2", "--out", str(d), "--formats", "vtk,usd,mp4,npz",
                 "--quiet"]) == 0
    record = RunRecord.read(d)
    written = [p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file()]
    assert len(written) >= 12
    assert [f for f in written if not record.owns(f)] == []
    assert not record.owns("data.csv") and not record.owns("vtk/fluid_00002.vti")  # frame 2 of 2 frames: not its
    assert record.owns("npz/.frame_00001.a1b2c3d4.tmp.npz")  # a temporary a kill -9 may leave


# ---- scene names and scene files ----

def test_a_scene_name_is_never_a_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    work = tmp_path / "a" / "b" / "c" / "d" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    assert main(["run", str(SCENES / "name-traversal.toml"), "--frames", "2", "--formats", "vtk,usd",
                 "--quiet"]) == 0
    out = work / "runs" / "outside-evil"
    assert (out / "run.json").is_file() and (out / "vtk" / "outside-evil.pvd").is_file()
    assert (out / "outside-evil.usdc").is_file()
    assert not (tmp_path / "outside").exists()
    assert [p.name for p in (work / "runs").iterdir()] == ["outside-evil"]


@pytest.mark.parametrize("scene, what", [("name-empty.toml", "is empty"), ("name-bidi.toml", "U+202E")])
def test_empty_and_bidi_override_scene_names_are_refused(scene: str, what: str, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert main(["run", str(SCENES / scene), "--out", str(out), "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert scene in line and "scene.name" in line and what in line
    assert not out.exists()


def test_a_scene_file_that_is_not_utf8_is_one_line_naming_file_line_and_column(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = SCENES / "not-utf8.toml"
    for argv in (["check", str(path)], ["run", str(path), "--out", str(tmp_path / "r"), "--quiet"],
                 ["info", str(path)]):
        assert main(argv) == 2, argv
        line = one_error_line(capsys.readouterr().err)
        assert f"{path}:3:6:" in line and "not UTF-8" in line, line
    assert not (tmp_path / "r").exists()
    with pytest.raises(fiberflow.SceneError, match="not UTF-8"):
        fiberflow.load(path)


def test_a_scene_path_that_is_a_folder_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "x.toml").mkdir()
    assert main(["check", str(tmp_path / "x.toml")]) == 2
    assert "x.toml" in one_error_line(capsys.readouterr().err)


# ---- counts: threads, formats, steps ----

@pytest.mark.parametrize("argv", [
    ["run", str(SMALL), "--threads", "-1"], ["run", str(SMALL), "--threads", "20000"],
    ["run", str(SMALL), "--threads", "lots"], ["run", str(SMALL), "--frames", "0"],
    ["info", str(SMALL), "--steps", "0"], ["info", str(SMALL), "--steps", "-3"],
    ["info", str(SMALL), "--warmup", "-1"], ["info", str(SMALL), "--threads", "0"],
])
def test_out_of_range_counts_are_usage_errors(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and ("must be" in err or "not an integer" in err), err


def test_a_huge_thread_count_is_refused_at_once_by_the_api() -> None:
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="threads must be between 1 and 256"):
        fiberflow.Simulation(tiny_box(), threads=1_000_000)
    assert time.perf_counter() - t0 < 5.0
    assert fiberflow.Simulation(tiny_box(), threads=3).threads == 3


def test_formats_naming_no_format_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(SMALL), "--out", str(tmp_path / "r"), "--formats", ",", "--quiet"]) == 2
    assert "--formats ',': no output format given" in one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "r").exists()


# ---- Ctrl-C at start-up, at the first frame and during the final assembly ----

def test_ctrl_c_during_the_final_assembly_leaves_a_resumable_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from fiberflow.export import usd

    out = tmp_path / "r"

    def ctrl_c(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(usd, "write_usd", ctrl_c)
    assert main(["run", str(SMALL), "--out", str(out), "--formats", "npz,usd", "--quiet"]) == 130
    err = capsys.readouterr().err
    assert "--resume" in err and "Traceback" not in err
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"
    assert not list(out.glob("*.usdc")) and not list(out.rglob(".*.tmp*"))
    monkeypatch.undo()
    assert main(["run", str(SMALL), "--out", str(out), "--resume", "--quiet"]) == 0
    assert (out / "hardening.usdc").is_file()
    assert json.loads((out / "run.json").read_text())["status"] == "complete"


def test_ctrl_c_at_the_first_frame_resumes_bitwise(reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from fiberflow.export import Recorder

    out = tmp_path / "r"

    def ctrl_c(self: Any, index: int | None = None) -> list[Path]:
        raise KeyboardInterrupt

    monkeypatch.setattr(Recorder, "capture", ctrl_c)
    assert main(["run", str(SMALL), "--out", str(out), "--formats", "npz", "--quiet"]) == 130
    assert "--resume" in capsys.readouterr().err
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"
    monkeypatch.undo()
    assert main(["run", str(SMALL), "--out", str(out), "--resume", "--quiet"]) == 0
    assert_same_frames(reference, out, 6)


def test_ctrl_c_before_the_first_checkpoint_says_how_to_start_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    real = runner.write_text

    def ctrl_c(target: Any, text: str) -> Path:
        if Path(target).name == "scene.toml":
            raise KeyboardInterrupt
        return real(target, text)

    monkeypatch.setattr(runner, "write_text", ctrl_c)
    assert main(["run", str(SMALL), "--out", str(out), "--quiet"]) == 130
    assert "--overwrite" in capsys.readouterr().err
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"
    monkeypatch.undo()
    assert main(["run", str(SMALL), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "before its first checkpoint" in one_error_line(capsys.readouterr().err)
    assert main(["run", str(SMALL), "--out", str(out), "--overwrite", "--quiet", "--formats", "npz"]) == 0


def test_a_run_directory_copied_elsewhere_still_resumes(reference: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    assert main(["run", str(SMALL), "--out", str(out), "--formats", "npz", "--quiet", "--stop-after-steps", "2"]) == 130
    moved = tmp_path / "moved"
    shutil.copytree(out, moved)
    assert main(["run", str(SMALL), "--out", str(moved), "--resume", "--quiet"]) == 0
    assert_same_frames(reference, moved, 6)


def test_ctrl_c_while_the_scene_loads_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    def ctrl_c(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(runner.Simulation, "from_toml", ctrl_c)
    assert main(["run", str(SMALL), "--out", str(tmp_path / "r"), "--quiet"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
