"""What the live viewer costs: simulation steps per second of a scene (default `hair-in-current`)
bare, against the same scene running in the viewer with a headless browser attached and drawing.

    python python/benchmarks/viewer_bench.py [--scene hair-in-current] [--seconds 15] [--rounds 2]

Bare and viewer runs alternate (`--rounds` times each) so that a change in the machine's load hits
both; the figures are the medians. Prints figures, passes or fails nothing. Needs Debian's chromium
(python/fiberflow/viewer/setup_browser.sh) for the browser; `--no-browser` measures the viewer alone.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import statistics
import sys
import time
from typing import Any

import fiberflow
from fiberflow.viewer.app import Viewer

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-dev-shm-usage",
]


def bare_rate(scene: str, seconds: float) -> float:
    """Steps per second of the scene stepped one step at a time, nothing else running."""
    sim = fiberflow.load(scene)
    sim.step(1)  # warm-up (first-step allocations)
    n0, t0 = sim.step_count, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        sim.step(1)
    return (sim.step_count - n0) / (time.perf_counter() - t0)


def viewer_rate(scene: str, seconds: float, render_hz: float, browser: Any) -> tuple[float, float]:
    """Steps per second while the viewer runs (and a browser tab draws it); also frames drawn per second."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    viewer = Viewer(fiberflow.load(scene), scene_name=scene, port=port, playing=False, render_hz=render_hz)
    viewer.start()
    page = None
    try:
        if browser is not None:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(180_000)
            page.goto(viewer.url)
            page.get_by_text("simulated time").first.wait_for()
        viewer.worker.play()
        viewer.worker.call(lambda sim: sim.step(1)).result(120)  # warm-up, as for the bare run
        n0 = viewer.worker.call(lambda sim: sim.step_count).result(120)
        frames0 = page.evaluate("() => performance.now()") if page is not None else 0.0
        raf = _count_frames_start(page)
        t0 = time.perf_counter()
        time.sleep(seconds)
        n1 = viewer.worker.call(lambda sim: sim.step_count).result(120)
        elapsed = time.perf_counter() - t0
        fps = _count_frames_stop(page, raf, frames0)
        return (n1 - n0) / elapsed, fps
    finally:
        if page is not None:
            page.close()
        viewer.stop()


def _count_frames_start(page: Any) -> bool:
    if page is None:
        return False
    page.evaluate(
        "() => { window.__ffFrames = 0; const f = () => { window.__ffFrames++; requestAnimationFrame(f); };"
        " requestAnimationFrame(f); }"
    )
    return True


def _count_frames_stop(page: Any, started: bool, t0_ms: float) -> float:
    if page is None or not started:
        return 0.0
    frames, now = page.evaluate("() => [window.__ffFrames, performance.now()]")
    return frames / max((now - t0_ms) / 1000.0, 1e-9)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="hair-in-current")
    ap.add_argument("--seconds", type=float, default=15.0, help="length of each measured run")
    ap.add_argument("--rounds", type=int, default=2, help="bare/viewer pairs, alternating")
    ap.add_argument("--render-hz", type=float, default=20.0)
    ap.add_argument("--no-browser", action="store_true", help="measure the viewer with no tab attached")
    args = ap.parse_args()

    chromium = os.environ.get("FIBERFLOW_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    use_browser = not args.no_browser
    if use_browser and not os.path.exists(chromium):
        print(
            f"viewer_bench: chromium not found at {chromium}; run setup_browser.sh or pass --no-browser",
            file=sys.stderr,
        )
        return 2
    pw = browser = None
    if use_browser:
        from playwright.sync_api import sync_playwright

        pw = sync_playwright().start()
        browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS, headless=True)
    bare: list[float] = []
    viewed: list[float] = []
    fps: list[float] = []
    try:
        for r in range(args.rounds):
            bare.append(bare_rate(args.scene, args.seconds))
            rate, frames = viewer_rate(args.scene, args.seconds, args.render_hz, browser)
            viewed.append(rate)
            fps.append(frames)
            print(
                f"round {r + 1}: bare {bare[-1]:.2f} steps/s, viewer {viewed[-1]:.2f} steps/s"
                + (f" (browser drawing {frames:.1f} frames/s)" if use_browser else ""),
                flush=True,
            )
    finally:
        if browser is not None:
            browser.close()
        if pw is not None:
            pw.stop()
    b, v = statistics.median(bare), statistics.median(viewed)
    where = "with a headless chromium tab attached (software WebGL)" if use_browser else "with no tab attached"
    print(
        f"{args.scene}: bare {b:.2f} steps/s; viewer {where} {v:.2f} steps/s; "
        f"viewer cost {100.0 * (1.0 - v / b):.1f}% (render {args.render_hz:g} Hz, {os.cpu_count()} CPUs)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
