"""docs/viewer.md states the viewer's defaults as the code has them: every option of its table
with the default `fiberflow view` parses to, and the *Record* formats the page starts with."""

from __future__ import annotations

import argparse
import re

import pytest
from conftest import REPO

pytest.importorskip("viser")
from fiberflow import viewer  # noqa: E402
from fiberflow.viewer.app import RECORD_FORMATS  # noqa: E402

DOC = (REPO / "docs" / "viewer.md").read_text()


def _table() -> dict[str, str]:
    """Option → documented default, from the options table."""
    rows = re.findall(r"^\| `([^`]+)` \| ([^|]+) \|", DOC, re.M)
    return {opt: default.strip().strip("`") for opt, default in rows}


def test_the_options_table_gives_the_parsed_defaults() -> None:
    p = argparse.ArgumentParser()
    viewer.add_arguments(p)
    parsed = vars(p.parse_args([]))
    table = _table()
    scene_default = next(v for k, v in parsed.items() if k.lower() == "scene")
    documented = {
        "SCENE": str(scene_default),
        "--host": str(parsed["host"]),
        "--port": str(parsed["port"]),
        "--paused": "on" if parsed["paused"] else "off",
        "--render-hz": f"{parsed['render_hz']:g}",
        "--idle-fps": str(parsed["idle_fps"]),
        "--out": str(parsed["out"]).rstrip("/") + "/",
    }
    for opt, value in documented.items():
        assert table.get(opt) == value, (opt, table.get(opt), value)


def test_record_formats_in_the_docs_are_the_page_default() -> None:
    m = re.search(r"\(default `([a-z, ]+)`;", DOC)
    assert m, "docs/viewer.md states no default Record formats"
    assert m.group(1).replace(" ", "") == RECORD_FORMATS.replace(" ", "")
